import os
import signal
import subprocess
import sys
import time

import pytest

from houses3k.cli import main
from houses3k.dataset import GenerateConfig, generate
from houses3k.model.ids import house_dir


def _tree_hashes(root):
    import hashlib

    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_same_files_whatever_the_order_and_worker_count(tmp_path, small_dataset):
    ref_root, ref_manifest = small_dataset
    out = tmp_path / "b"
    # another order: set B first, then batch 6 alone, then everything, with two workers
    generate(GenerateConfig(out=out, batches="6,1", sets="B", houses="44", workers=1, progress=False))
    generate(GenerateConfig(out=out, batches="6", sets="A", houses="44", workers=1, progress=False))
    manifest = generate(GenerateConfig(out=out, batches="1,6", sets="A-B", houses="44", workers=2,
                                       progress=False))
    assert manifest == ref_manifest
    assert _tree_hashes(out) == _tree_hashes(ref_root)


def test_rerun_skips_complete_houses_and_redoes_a_half_written_one(tmp_path):
    out = tmp_path / "ds"
    cfg = GenerateConfig(out=out, batches="2", sets="A-B", houses="3", workers=1, progress=False)
    first = generate(cfg)
    a, b = house_dir(out, "BAT2_SETA_HOUSE3"), house_dir(out, "BAT2_SETB_HOUSE3")
    mtime_a = (a / "meta.json").stat().st_mtime_ns
    obj_b = b / "BAT2_SETB_HOUSE3.obj"
    obj_b.write_bytes(obj_b.read_bytes()[: obj_b.stat().st_size // 2])   # half-written file
    (b / ".BAT2_SETB_HOUSE3.tmp-123.png").write_bytes(b"junk")           # leftover of a crash
    again = generate(cfg)
    assert (a / "meta.json").stat().st_mtime_ns == mtime_a                # untouched
    assert again == first                                                  # redone, identical
    assert not list(b.glob("*.tmp-*"))


def test_texture_overrides_are_applied_and_undone(tmp_path):
    import json

    out = tmp_path / "ds"
    cfg = GenerateConfig(out=out, batches="3", sets="B", houses="7", workers=1, progress=False)
    plain = generate(cfg)
    (out / "texture_overrides.json").write_text(json.dumps({"BAT3_SETB_HOUSE7": {"detail": 1.6, "variant": 1}}))
    redesigned = generate(cfg)
    meta = json.loads((house_dir(out, "BAT3_SETB_HOUSE7") / "meta.json").read_text())
    assert meta["texture"]["detail"] == 1.6 and redesigned["dataset_hash"] != plain["dataset_hash"]
    (out / "texture_overrides.json").unlink()
    assert generate(cfg) == plain            # back to the default textures, byte for byte


@pytest.mark.slow
def test_a_killed_run_resumes_to_the_same_dataset(tmp_path, small_dataset):
    ref_root, ref_manifest = small_dataset
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "houses3k.cli", "generate", "--out", str(out), "--batches", "1,6",
           "--sets", "A-B", "--houses", "44", "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob("BATCH_*/Set_*/*/meta.json")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)   # no chance to clean up: the harshest interruption
    proc.wait()
    done = list(out.glob("BATCH_*/Set_*/*/meta.json"))
    assert 1 <= len(done) < 4
    assert not (out / "manifest.json").exists()
    manifest = generate(GenerateConfig(out=out, batches="1,6", sets="A-B", houses="44", workers=1,
                                       progress=False))
    assert manifest == ref_manifest
    assert _tree_hashes(out) == _tree_hashes(ref_root)


@pytest.mark.parametrize("args,message", [
    (["--batches", "0-3"], "batches: '0-3' is outside 1-12"),
    (["--sets", "A-G"], "sets: 'A-G' is outside A-E"),
    (["--houses", "51"], "houses: '51' is outside 1-50"),
    (["--houses", "5-2"], "houses: '5-2' is reversed (write 2-5)"),
    (["--formats", "obj,fbx"], "formats: unknown fbx"),
    (["--workers", "-2"], "workers: must be 0"),
])
def test_bad_cli_arguments_give_clear_errors(tmp_path, capsys, args, message):
    rc = main(["generate", "--out", str(tmp_path / "x"), "--no-progress", *args])
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_broken_module_file_stops_the_cli_before_any_work(modules_copy, tmp_path, capsys, monkeypatch):
    (modules_copy / "walls.toml").write_text("[plain]\nstorey_height_m = 'tall'\n")
    monkeypatch.setenv("HOUSES3K_MODULES", str(modules_copy))
    rc = main(["generate", "--out", str(tmp_path / "x"), "--no-progress", "--houses", "1", "--batches", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "walls.toml: [plain].storey_height_m" in err


def test_show_writes_a_picture(tmp_path):
    from PIL import Image

    out = tmp_path / "h.png"
    assert main(["show", "BAT1_SETA_HOUSE2", "--out", str(out), "--width", "160", "--height", "120"]) == 0
    import numpy as np

    img = Image.open(out)
    assert img.size == (160, 120)
    colours = np.unique(np.asarray(img.convert("RGB")).reshape(-1, 3), axis=0)
    assert len(colours) > 200   # a textured house, not a blank


def test_an_out_under_a_regular_file_is_one_line_of_error(tmp_path, capsys):
    (tmp_path / "plain").write_text("not a folder")
    rc = main(["generate", "--out", str(tmp_path / "plain" / "ds"), "--no-progress", "--houses", "1", "--sets", "A"])
    err = capsys.readouterr().err
    assert rc == 2 and f"{tmp_path / 'plain'} is a file, not a directory" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_rerun_says_how_many_houses_it_skipped_as_complete(tmp_path, capsys):
    args = ["generate", "--out", str(tmp_path / "ds"), "--no-progress", "--batches", "2", "--houses", "3",
            "--sets", "A-B", "--formats", "obj", "--workers", "1"]
    assert main(args) == 0
    assert "2 built, 0 skipped as complete" in capsys.readouterr().out
    assert main(args) == 0
    assert "0 built, 2 skipped as complete" in capsys.readouterr().out



def test_the_structure_sheet_shows_every_structure_type_and_complex_part_from_four_sides(vocab):
    import numpy as np

    from houses3k.design.sampler import sample_design
    from houses3k.gallery import CLOSE_UPS, PARTS, SIDES, first_of_each_structure, structure_sheet

    found = first_of_each_structure(0, vocab)
    assert set(found) == set(vocab.structures) | set(PARTS)
    assert all(found[p] is not None for p in PARTS)   # every complex part is used by some batch
    for name, where in found.items():
        if where is None:
            continue
        design = sample_design(vocab, *where, 0)   # the geometry named is one of that type
        assert PARTS[name](design) if name in PARTS else design.style["structure"] == name
    sheet = structure_sheet(tile=(64, 48), progress=False)
    assert sheet.shape == (24 + 48 * len(found), 170 + 64 * (len(SIDES) + 1), 3)
    assert set(CLOSE_UPS) <= set(PARTS)
    for i, (name, where) in enumerate(found.items()):
        row = sheet[24 + 48 * i: 24 + 48 * (i + 1), 170:]
        n = len(SIDES) + (name in CLOSE_UPS)
        tiles = [row[:, 64 * j: 64 * (j + 1)] for j in range(len(SIDES) + 1)]
        if where is not None:   # four rendered views and a part's close view, each its own picture
            assert all(len(np.unique(t.reshape(-1, 3), axis=0)) > 50 for t in tiles[:n])
            assert not any(np.array_equal(a, b) for k, a in enumerate(tiles[:n]) for b in tiles[k + 1:n])
            assert (tiles[-1] == tiles[-1][0, 0]).all() == (name not in CLOSE_UPS)   # no close view: blank
