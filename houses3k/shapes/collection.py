"""A seeded set of shapes on disk: per shape ``NAME.obj`` (the body, metres, z up),
``NAME_gt.ply`` (its ground-truth points with normals) and ``NAME.json`` (family, size, genus,
the files' digests), and the set's ``manifest.json`` naming the generator version and a hash of
every shape's files (``shapes_hash``: the same seed and count give the same hash).

:func:`generate_shapes` builds the shapes not yet on disk (all cores by default, a progress bar,
each file written atomically) and writes the manifest last, so an interrupted run resumes where it
stopped and never leaves a half-written file.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from groundwork.atomic import sha256_file, write_bytes, write_text
from groundwork.executor import run_tasks
from houses3k.export.ply import write_ply
from houses3k.shapes.families import FAMILIES
from houses3k.shapes.shape import SHAPES_VERSION, Shape, ShapeId, build_shape


def obj_bytes(shape: Shape) -> bytes:
    """The body as a Wavefront OBJ: vertices to the micrometre, faces 1-based."""
    lines = [f"# {shape.id.name} ({shape.id.family}), houses3k shapes {SHAPES_VERSION}, metres, z up"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in shape.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in shape.faces]
    return ("\n".join(lines) + "\n").encode()


def write_shape(sid: ShapeId, out: str | Path) -> dict[str, Any]:
    """Build shape ``sid`` and write its three files under ``out``; its metadata."""
    shape = build_shape(sid)
    out = Path(out)
    obj, ply = out / f"{sid.name}.obj", out / f"{sid.name}_gt.ply"
    write_bytes(obj, obj_bytes(shape))
    write_ply(ply, shape.points, shape.normals, f"{sid.name} ground truth, houses3k shapes {SHAPES_VERSION}")
    meta = {"name": sid.name, "seed": sid.seed, "index": sid.index, "family": sid.family,
            "shapes_version": SHAPES_VERSION, "size_m": [round(float(x), 6) for x in shape.size_m],
            "faces": len(shape.faces), "genus": shape.genus, "gt_points": len(shape.points),
            "files": {obj.name: sha256_file(obj), ply.name: sha256_file(ply)}}
    write_text(out / f"{sid.name}.json", json.dumps(meta, indent=1) + "\n")
    return meta


def _done(out: Path, sid: ShapeId) -> dict[str, Any] | None:
    """The metadata of shape ``sid`` if its files are all on disk, of this generator version,
    with the digests the metadata names; else None (it is built again)."""
    path = out / f"{sid.name}.json"
    if not path.exists():
        return None
    meta = json.loads(path.read_text())
    if meta.get("shapes_version") != SHAPES_VERSION:
        return None
    for name, digest in meta["files"].items():
        if not (out / name).exists() or sha256_file(out / name) != digest:
            return None
    return meta


def shapes_hash(metas: list[dict[str, Any]]) -> str:
    """One digest of a set's shapes: of every shape's name and its files' digests, in index order."""
    h = hashlib.sha256()
    for m in sorted(metas, key=lambda m: m["index"]):
        h.update(json.dumps([m["name"], sorted(m["files"].items())]).encode())
    return h.hexdigest()


def generate_shapes(out: str | Path, count: int, seed: int = 0, workers: int = 0, executor: str = "local",
                    ray_address: str | None = None, progress: bool = True) -> dict[str, Any]:
    """Shapes 0..``count``-1 of ``seed`` under ``out`` (those already there kept), and the
    manifest; returns the manifest."""
    if count < 1:
        raise ValueError(f"count: at least 1 shape, got {count}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ids = [ShapeId(seed, i) for i in range(count)]
    metas = {sid.index: m for sid in ids if (m := _done(out, sid)) is not None}
    todo = [(sid, str(out)) for sid in ids if sid.index not in metas]
    bar = tqdm(total=count, initial=len(metas), desc="shapes", unit="shape", disable=not progress)
    for task, meta in run_tasks(write_shape, todo, workers, executor, ray_address):
        metas[task[0].index] = meta
        bar.update()
    bar.close()
    rows = [metas[i] for i in range(count)]
    manifest = {"shapes_version": SHAPES_VERSION, "seed": seed, "count": count, "shapes_hash": shapes_hash(rows),
                "families": {f: sum(m["family"] == f for m in rows) for f in FAMILIES},
                "shapes": [{k: m[k] for k in ("name", "family", "size_m", "genus")} for m in rows]}
    write_text(out / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    return manifest


def read_shape_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) m, faces (F, 3) 0-based) of a shape's OBJ, as :func:`obj_bytes` writes it."""
    v, f = [], []
    for line in Path(path).read_text().splitlines():
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            f.append([int(x) - 1 for x in line.split()[1:4]])
    return np.array(v, dtype=np.float64), np.array(f, dtype=np.int64)
