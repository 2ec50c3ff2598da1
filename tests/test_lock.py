"""The lock (constraints.txt), the ranges (pyproject.toml) and the published dataset's record
(houses3k.release) tell one story, and a generation records and checks its library versions."""
import json
import re
from pathlib import Path

import tomllib
from packaging.requirements import Requirement

from houses3k.dataset import GenerateConfig, generate
from houses3k.model.ids import house_dir
from houses3k.release import (
    DATASET_LIBRARIES,
    RELEASED_DATASET,
    installed_versions,
)

ROOT = Path(__file__).resolve().parents[1]


def _lock() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, ver = line.partition("==")
            assert ver, f"constraints.txt: {line!r} is not an exact pin"
            pins[re.sub(r"[-_.]+", "-", name).lower()] = ver
    return pins


def test_the_lock_pins_every_library_that_shapes_a_byte_at_the_published_versions():
    pins = _lock()
    assert "not installed" not in installed_versions().values()   # DATASET_LIBRARIES are distribution names
    for name in DATASET_LIBRARIES:
        assert pins.get(name) == RELEASED_DATASET["libraries"][name], name
    for name in ("torch", "stable-baselines3", "gymnasium", "onnx", "onnxruntime", "open3d", "numba", "pycolmap"):
        assert name in pins, f"constraints.txt does not pin {name}, which shapes a score"
    assert pins["torch"] == "2.13.0"   # the CPU wheel on disk


def test_the_ranges_admit_the_lock_and_stop_below_an_untested_major():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    reqs += [Requirement(r) for extra in project["optional-dependencies"].values() for r in extra]
    pins = _lock()
    for req in reqs:
        name = re.sub(r"[-_.]+", "-", req.name).lower()
        if name == project["name"]:   # an extra that takes in another (test includes serve)
            continue
        assert any(s.operator == "<" for s in req.specifier), f"{req}: no upper bound"
        if name in pins:
            assert req.specifier.contains(pins[name]), f"{req} excludes the locked {pins[name]}"


def test_a_generation_records_its_libraries_and_warns_when_they_are_not_the_published(tmp_path, monkeypatch, capsys):
    import houses3k.dataset as gen

    cfg = GenerateConfig(
        out=tmp_path / "ds", batches="3", sets="A", houses="2", formats="obj", workers=1, progress=False
    )
    other = {**installed_versions(), "manifold3d": "0.0.1"}
    monkeypatch.setattr(gen, "installed_versions", lambda: other)
    first = generate(cfg)
    assert (
        "manifold3d " + RELEASED_DATASET["libraries"]["manifold3d"] + " (published) vs 0.0.1 (here)"
        in capsys.readouterr().err
    )
    meta = json.loads((house_dir(tmp_path / "ds", "BAT3_SETA_HOUSE2") / "meta.json").read_text())
    assert meta["libraries"] == installed_versions()  # what the files were really written with
    monkeypatch.undo()
    again = generate(cfg)
    assert again["libraries"] == installed_versions()
    assert again["dataset_hash"] == first["dataset_hash"]
    if installed_versions() == RELEASED_DATASET["libraries"]:
        assert "differ from the versions" not in capsys.readouterr().err


def test_a_house_written_under_other_library_versions_is_redone(tmp_path):
    cfg = GenerateConfig(
        out=tmp_path / "ds", batches="3", sets="A", houses="2", formats="obj", workers=1, progress=False
    )
    generate(cfg)
    meta_path = house_dir(tmp_path / "ds", "BAT3_SETA_HOUSE2") / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["libraries"]["manifold3d"] = "3.5.5"
    meta_path.write_text(json.dumps(meta))
    before = meta_path.stat().st_mtime_ns
    generate(cfg)
    assert meta_path.stat().st_mtime_ns != before
    assert json.loads(meta_path.read_text())["libraries"] == installed_versions()
