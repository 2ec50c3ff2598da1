"""Built scan targets kept on disk, so that a reset on any house of a split is a file read, not a
house build: one ``.npz`` per house and target settings under a store directory (by default
``~/.cache/scanrl/targets``, or ``$SCANRL_CACHE/targets``).

A file's name is a digest of everything the target depends on: the house id and seed, the
generator version and the versions of the libraries that shape its bytes (an in-memory build) or
the dataset files' contents (a house read from ``data_dir``), the code that builds a target (the
generator's modules and vocabulary, scanrl's targets and reconstruction; :func:`code_digest`),
the scene radius, the ground, the TSDF grid and the coverage threshold. A store filled by other
code is never read as this code's, so a training run cannot depend on what a machine's store
holds. A stored target equals a fresh build bit for bit: its
mesh, texture and ground-truth points as built, and its coverage probe with the tracking tables
of the grid it was stored for. Files are written atomically; an unreadable one is rebuilt.
"""
from __future__ import annotations

import hashlib
import json
import zipfile
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path

import numpy as np

from groundwork.atomic import atomic_path, sha256_file
from houses3k.release import installed_versions
from houses3k.render.scene import Scene
from houses3k.shapes.shape import SHAPES_VERSION
from houses3k.version import GENERATOR_VERSION
from scanrl.config import EnvConfig, default_store_dir
from scanrl.recon.coverage import CoverageProbe
from scanrl.recon.tsdf import TSDF
from scanrl.targets import BUNNY_PATH, Target, dataset_house_files, env_target, target_kind

STORE_VERSION = 1

#: (package, the parts of it that shape a built target): the house's geometry, textures and
#: scene, and the target's scaling, ground truth, coverage probe and the grid's tracking tables
TARGET_CODE = (("houses3k", ("mesh", "model", "design", "parts", "texture", "render", "modules", "builder.py",
                             "reader.py", "version.py", "shapes")),
               ("scanrl", ("targets.py", "recon")))


@lru_cache(maxsize=1)
def code_digest() -> str:
    """The digest of :data:`TARGET_CODE` as installed: each file's bytes, by path (any edit gives
    another digest: a store is rebuilt rather than trusted)."""
    import importlib.util

    parts = []
    for package, names in TARGET_CODE:
        root = Path(importlib.util.find_spec(package).origin).parent
        for name in names:
            files = sorted((root / name).rglob("*")) if (root / name).is_dir() else [root / name]
            for f in files:
                if f.suffix in (".py", ".toml"):
                    parts.append(f"{package}/{f.relative_to(root)}:{hashlib.sha256(f.read_bytes()).hexdigest()}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def prepare(houses: list[str], cfg: EnvConfig, data_dir: str | Path | None = None, root: str | Path | None = None,
            workers: int = 0, progress: bool = True) -> int:
    """Build and store the target of every house of ``houses`` not yet stored, in parallel over
    ``workers`` processes (0: all cores), with a progress bar; returns how many were built."""
    # the executor and tqdm: only where a store is prepared
    from tqdm import tqdm

    from groundwork.executor import run_tasks

    store = TargetStore(root)
    todo = [h for h in houses if not store.path(store.key(h, cfg, data_dir), h).exists()]
    tasks = [(h, cfg, None if data_dir is None else str(data_dir), str(store.root)) for h in todo]
    with tqdm(total=len(houses), initial=len(houses) - len(todo), desc="targets", unit="house",
              disable=not progress, dynamic_ncols=True) as bar:
        for _ in run_tasks(_prepare_one, tasks, workers):
            bar.update(1)
    return len(todo)


def _prepare_one(house_id: str, cfg: EnvConfig, data_dir: str | None, root: str) -> str:
    return str(TargetStore(root).get(house_id, cfg, data_dir).name)


def source_of(house_id: str, data_dir: str | Path | None) -> dict:
    """What a target is built from: the generator and its libraries (a house in memory), the
    digests of its dataset files (a house of ``data_dir``), the shapes generator and its
    libraries (a shape), or the mesh file's digest (the bunny)."""
    kind = target_kind(house_id)
    if kind == "shape":
        return {"shapes": SHAPES_VERSION, "libraries": installed_versions()}
    if kind == "mesh":
        return {"file": sha256_file(BUNNY_PATH)}
    if data_dir is None:
        return {"generator": GENERATOR_VERSION, "libraries": installed_versions()}
    return {"files": {p.name: sha256_file(p) for p in dataset_house_files(house_id, data_dir)}}


class TargetStore:
    """Targets on disk under ``root``: :meth:`get` one, built and stored if missing."""

    def __init__(self, root: str | Path | None = None):
        self.root = Path(root) if root else default_store_dir()

    def key(self, house_id: str, cfg: EnvConfig, data_dir: str | Path | None = None) -> str:
        """The digest of what ``house_id``'s target depends on under env settings ``cfg``."""
        doc = {"store": STORE_VERSION, "house": str(house_id), "seed": cfg.seed, "code": code_digest(),
               "source": source_of(house_id, data_dir), "radius": cfg.scene_radius, "ground": cfg.ground,
               "tsdf": asdict(cfg.tsdf), "threshold": cfg.coverage_threshold, "texels_per_m": cfg.texels_per_m}
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:32]

    def get(self, house_id: str, cfg: EnvConfig, data_dir: str | Path | None = None) -> Target:
        """The target of ``house_id`` under env settings ``cfg``: read from the store, or built
        (:func:`scanrl.targets.env_target`), given the tracking tables of ``cfg``'s grid,
        and stored."""
        key = self.key(house_id, cfg, data_dir)
        t = self.load(key, house_id)
        if t is None:
            t = env_target(house_id, cfg, data_dir)
            TSDF(cfg.tsdf).track(t.probe)   # fills the probe's tracking tables, the costly part of a reset
            self.save(key, t)
        return t

    def path(self, key: str, house_id: str) -> Path:
        return self.root / f"{house_id}-{key}.npz"

    def load(self, key: str, house_id: str) -> Target | None:
        """The stored target, or None if there is none (or it cannot be read)."""
        p = self.path(key, house_id)
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except (FileNotFoundError, OSError, ValueError, zipfile.BadZipFile, EOFError):
            return None
        return _target_from(arrays)

    def save(self, key: str, target: Target) -> Path:
        p = self.path(key, target.name)
        p.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(p) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **_arrays_of(target))
        return p


def _arrays_of(t: Target) -> dict[str, np.ndarray]:
    s = t.scene
    out = {"name": np.array(t.name), "vertices": t.vertices, "faces": t.faces, "gt_points": t.gt_points,
           "scale": np.float64(t.scale), "ground_size": np.float64(s.ground_size),
           "face_material": s.face_material}
    if s.uv is not None:
        out["uv"] = s.uv
    if s.texture is not None:
        out["texture"] = s.texture
    out.update({f"probe_{k}": v for k, v in t.probe.arrays().items()})
    for (n, nb), (bricks, pool) in t.probe.track_cache.items():
        out[f"track_{n}_{nb}_bricks"], out[f"track_{n}_{nb}_pool"] = bricks, pool
    return out


def _target_from(a: dict[str, np.ndarray]) -> Target:
    scene = Scene(a["vertices"], a["faces"], a.get("uv"), a.get("texture"), a["face_material"],
                  ground_size=float(a["ground_size"]))
    probe = CoverageProbe.from_arrays({k[len("probe_"):]: v for k, v in a.items() if k.startswith("probe_")})
    for k in a:
        if k.startswith("track_") and k.endswith("_bricks"):
            n, nb = (int(x) for x in k.split("_")[1:3])
            probe.track_cache[(n, nb)] = (a[k], a[f"track_{n}_{nb}_pool"])
    return Target(name=str(a["name"]), scene=scene, vertices=a["vertices"], faces=a["faces"],
                  gt_points=a["gt_points"], scale=float(a["scale"]), probe=probe)
