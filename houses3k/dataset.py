"""``houses3k generate``: rebuild the dataset on disk, in parallel, resumable, deterministic.

One task is one geometry (its texture sets share the mesh), run in a worker process that
writes its houses' folders directly: the output directory must be visible to every worker.
Each file is written atomically and ``meta.json`` last, so an interrupted run leaves no partial
house that a rerun would trust. The manifest is rebuilt from the metas of every complete house
on disk, sorted, so it does not depend on order or worker count.
"""
from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from groundwork.atomic import sha256_file, write_text
from groundwork.executor import run_tasks
from groundwork.options import option
from houses3k.builder import build_geometry, build_house
from houses3k.export.house_files import dumps, read_complete_meta, write_house
from houses3k.export.registry import check_formats
from houses3k.mesh.groundtruth import ground_truth_points
from houses3k.model.ids import ALL_BATCHES, HouseId, geometry_key, parse_int_range, parse_set_range
from houses3k.model.vocabulary import load_vocabulary
from houses3k.release import (
    RELEASED_DATASET,
    installed_versions,
    version_differences,
)
from houses3k.texture.paint import DEFAULT_TEXELS_PER_M
from houses3k.texture.redesigns import texture_params
from houses3k.version import GENERATOR_VERSION


@dataclass
class GenerateConfig:
    """Settings of a dataset generation run."""

    out: Path = option(Path("out/houses3k"), "output directory (the dataset root)")
    batches: str = option(ALL_BATCHES, f"batches to build, e.g. {ALL_BATCHES} or 1,6")
    sets: str = option("A-E", "texture sets, e.g. A-E or A")
    houses: str = option("1-50", "geometry numbers, e.g. 1-50 or 44")
    formats: str = option("obj,usd", "mesh formats: obj, usd or obj,usd")
    workers: int = option(0, "worker processes (0 = all cores)")
    executor: str = option("local", "local (processes on this machine) or ray (a Ray cluster)")
    ray_address: str = option("", "Ray cluster address (default: a local Ray instance)")
    seed: int = option(0, "dataset seed; every house seed derives from it and the house id")
    texels_per_m: float = option(DEFAULT_TEXELS_PER_M, "texture resolution in texels per metre")
    progress: bool = option(True, "show a progress bar")

    def format_tuple(self) -> tuple[str, ...]:
        fmts = tuple(sorted({f.strip().lower() for f in self.formats.split(",") if f.strip()}))
        return check_formats(fmts)

    def house_ids(self) -> list[HouseId]:
        batches = parse_int_range(self.batches, 1, 12, "batches")
        numbers = parse_int_range(self.houses, 1, 50, "houses")
        sets = parse_set_range(self.sets)
        return [HouseId(b, s, n) for b in batches for n in numbers for s in sets]


def _expect(cfg: GenerateConfig, fmts: tuple[str, ...]) -> dict[str, Any]:
    # generate() adds each house's texture settings (houses3k.texture.redesigns): a house redesigned by
    # the QC and later reset to the defaults must be redone, not trusted
    # the library versions too: a house written under other versions has other bytes, and a
    # resumed run must not mix the two in one dataset
    return {
        "generator_version": GENERATOR_VERSION,
        "seed": cfg.seed,
        "formats": list(fmts),
        "texture": {"texels_per_m": cfg.texels_per_m},
        "libraries": installed_versions(),
    }


def _overrides(out: Path) -> dict[str, dict[str, Any]]:
    """Texture settings per house set by the texture QC's redesign loop (see houses3k.texture.redesigns)."""
    path = out / "texture_overrides.json"
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None


def build_and_write(
    batch: int,
    number: int,
    sets: tuple[str, ...],
    out: str,
    seed: int,
    fmts: tuple[str, ...],
    texels_per_m: float,
    overrides: dict[str, dict[str, Any]],
) -> list[dict[str, Any]]:
    """Worker task: build one geometry and write the houses of ``sets``; returns their metas."""
    vocab = load_vocabulary()
    hid = geometry_key(batch, number)
    try:
        geometry = build_geometry(batch, number, seed, vocab)
        gt = ground_truth_points(geometry, seed)
        metas = []
        for i, s in enumerate(sets):
            hid = HouseId(batch, s, number)
            house = build_house(
                hid, seed=seed, vocab=vocab, geometry=geometry, texels_per_m=texels_per_m, overrides=overrides
            )
            # the sets of a geometry write the same OBJ but for the lines that name the house (one
            # mesh, one atlas layout): reloading the first checks them all
            metas.append(write_house(house, Path(out), fmts, gt=gt, reload_check=i == 0))
    except Exception as exc:  # the worker's traceback loses which house it was building
        raise RuntimeError(f"{hid}: {type(exc).__name__}: {exc}") from exc
    return metas


def generate(cfg: GenerateConfig, counts: dict[str, int] | None = None) -> dict[str, Any]:
    """Run the generation described by ``cfg``; returns the manifest it wrote. ``counts``, if
    given, gets ``skipped`` (houses already complete on disk) and ``built`` (houses written)."""
    vocab = load_vocabulary()  # a broken module file fails here, before any worker starts
    fmts = cfg.format_tuple()
    differ = version_differences(RELEASED_DATASET["libraries"], installed_versions())
    if differ:
        print(
            "houses3k generate: these libraries differ from the versions the published dataset "
            f"(hash {RELEASED_DATASET['dataset_hash'][:16]}) was made with:\n  "
            + "\n  ".join(differ)
            + "\nthe files and the dataset hash will differ from the published ones, and `benchmark` will refuse "
            "the dataset; install from the lock (pip install -c constraints.txt ...) to match them",
            file=sys.stderr,
        )
    ids = cfg.house_ids()
    out = Path(cfg.out)
    blocker = next((p for p in (out, *out.parents) if p.exists() and not p.is_dir()), None)
    if blocker is not None:
        raise NotADirectoryError(f"--out {out}: {blocker} is a file, not a directory")
    out.mkdir(parents=True, exist_ok=True)
    expect = _expect(cfg, fmts)
    overrides = _overrides(out)
    todo: dict[tuple[int, int], list[str]] = {}
    done = 0
    for hid in ids:
        exp = dict(expect)
        exp["texture"] = {**exp["texture"], **texture_params(hid, cfg.seed, vocab, overrides).as_dict()}
        if read_complete_meta(out / hid.relative_dir(), exp) is None:
            todo.setdefault((hid.batch, hid.number), []).append(hid.set)
        else:
            done += 1
    tasks = [
        (b, n, tuple(sets), str(out), cfg.seed, fmts, cfg.texels_per_m, overrides)
        for (b, n), sets in sorted(todo.items())
    ]
    bar = tqdm(
        total=len(ids),
        initial=done,
        unit="house",
        desc="houses3k generate",
        disable=not cfg.progress,
        file=sys.stderr,
        dynamic_ncols=True,
    )
    try:
        for _task, metas in run_tasks(build_and_write, tasks, cfg.workers, cfg.executor, cfg.ray_address or None):
            bar.update(len(metas))
    except KeyboardInterrupt:
        bar.close()
        print(
            f"\ninterrupted: {bar.n} of {len(ids)} houses complete; rerun the same command to resume", file=sys.stderr
        )
        raise
    bar.close()
    if counts is not None:
        counts.update(skipped=done, built=len(ids) - done)
    return write_manifest(out, cfg.seed)


def write_manifest(out: Path, seed: int) -> dict[str, Any]:
    """Write ``out/manifest.json`` listing every file of every complete house on disk."""
    files = []
    houses = 0
    for meta_path in sorted(out.glob("BATCH_*/Set_*/*/meta.json")):
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError:
            continue
        folder = meta_path.parent
        rel = folder.relative_to(out).as_posix()
        houses += 1
        for name, info in sorted(meta.get("files", {}).items()):
            files.append({"path": f"{rel}/{name}", "sha256": info["sha256"], "size": info["size"]})
        files.append({"path": f"{rel}/meta.json", "sha256": sha256_file(meta_path), "size": meta_path.stat().st_size})
    files.sort(key=lambda f: f["path"])

    digest = hashlib.sha256(dumps(files).encode()).hexdigest()
    manifest = {
        "dataset": "Houses3K",
        "generator_version": GENERATOR_VERSION,
        "seed": seed,
        "houses": houses,
        "dataset_hash": digest,
        "libraries": installed_versions(),
        "files": files,
    }
    write_text(out / "manifest.json", dumps(manifest))
    return manifest
