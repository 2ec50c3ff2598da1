"""Closed shells per geometry with the installed manifold3d: does every house come out as one body?

For each geometry the design is assembled (every body part unioned, recesses cut, inserts
unioned), and the result is welded by position and split into closed shells by shared edges
(trimesh's ``body_count`` rule): one shell is one body; a second shell is a detached sliver or
a sealed cavity (a shell of negative volume). ``manifold3d`` components (its ``decompose``) are
listed beside, because they can disagree. Last, the generator's own check is run, which must
refuse every house that is not one shell.

The reference is the count of one-shell geometries itself: the goal is all of them, under every
manifold3d version the lock allows. Run it under each version to compare:

    python perf/csg_bodies.py [--batches 1-12] [--houses 1-50] [--workers 0] [--json OUT.json]
    # another version, without touching the venv:
    pip install --target /tmp/m3d-3.5 --no-deps manifold3d==3.5.5
    PYTHONPATH=/tmp/m3d-3.5 python perf/csg_bodies.py
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from collections import Counter
from importlib.metadata import version
from pathlib import Path

import numpy as np
from tqdm import tqdm

from groundwork.executor import run_tasks
from houses3k.model.ids import ALL_BATCHES, parse_int_range


def count_bodies(batch: int, number: int) -> dict:
    """Shells, cavities and manifold3d components of one geometry's raw union, and the verdict
    of :func:`houses3k.builder.build_geometry`."""
    from houses3k.builder import assemble, build_geometry
    from houses3k.design.sampler import sample_design
    from houses3k.mesh.watertight import NotWatertightError, shell_labels, shell_volumes
    from houses3k.model.vocabulary import load_vocabulary

    vocab = load_vocabulary()
    solid, _ = assemble(sample_design(vocab, batch, number, 0))
    mesh = solid.to_mesh64()
    props = np.asarray(mesh.vert_properties, dtype=np.float64)
    verts = props.reshape(len(props), -1)[:, :3]
    uniq, inverse = np.unique(verts, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)]
    labels = shell_labels(faces)
    vols = shell_volumes(uniq, faces, labels)
    main = int(np.argmax(vols))
    extra = [float(v) for i, v in enumerate(vols) if i != main]
    digest, final_shells = None, None
    try:
        g = build_geometry(batch, number, 0, vocab)
        verdict = "accepted"
        final_shells = int(len(np.unique(shell_labels(g.faces))))
        digest = hashlib.sha256(b"".join(a.tobytes() for a in (g.vertices, g.faces, g.face_material))).hexdigest()
    except NotWatertightError as exc:
        verdict = f"refused: {exc}"
    return {"batch": batch, "number": number, "shells": int(len(vols)),
            "cavities": sum(v < 0 for v in extra), "slivers": sum(v >= 0 for v in extra),
            "extra_m3": extra, "manifold_components": len(solid.decompose()), "genus": int(solid.genus()),
            "build": verdict, "final_shells": final_shells, "geometry_sha256": digest}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", default=ALL_BATCHES)
    ap.add_argument("--houses", default="1-50")
    ap.add_argument("--workers", type=int, default=0, help="processes (0 = all cores)")
    ap.add_argument("--json", type=Path, help="write every geometry's counts here")
    args = ap.parse_args()
    tasks = [(b, n) for b in parse_int_range(args.batches, 1, 12, "batches")
             for n in parse_int_range(args.houses, 1, 50, "houses")]
    t0 = time.perf_counter()
    rows = [r for _, r in tqdm(run_tasks(count_bodies, tasks, workers=args.workers), total=len(tasks),
                               desc="geometries", unit="geom")]
    rows.sort(key=lambda r: (r["batch"], r["number"]))
    wall = time.perf_counter() - t0
    m3d = version("manifold3d")
    shells = Counter(r["shells"] for r in rows)
    one = shells.get(1, 0)
    accepted = [r for r in rows if r["build"] == "accepted"]
    one_final = sum(r["final_shells"] == 1 for r in accepted)
    print(f"manifold3d {m3d}: {len(rows)} geometries in {wall:.1f} s")
    print("raw union, shells per geometry: " + ", ".join(f"{k}: {v}" for k, v in sorted(shells.items())))
    print(f"raw union, one shell: {one}/{len(rows)}; with a sealed pocket: {sum(r['cavities'] > 0 for r in rows)}; "
          f"with a detached sliver: {sum(r['slivers'] > 0 for r in rows)}; "
          f"manifold3d components > 1: {sum(r['manifold_components'] > 1 for r in rows)}")
    print(f"generator: accepted {len(accepted)}/{len(rows)}, refused {len(rows) - len(accepted)}; "
          f"accepted and one closed shell: {one_final}/{len(accepted)}")
    print(f"one body: {one_final}/{len(rows)} = {one_final / len(rows):.3f} of the reference (every geometry)")
    for r in [r for r in rows if r["shells"] != 1][:20]:
        print(f"  BAT{r['batch']}_HOUSE{r['number']}: {r['shells']} shells ({r['cavities']} pockets, "
              f"{r['slivers']} slivers, largest extra {max(map(abs, r['extra_m3'])):.2e} m^3), "
              f"manifold components {r['manifold_components']}; {r['build']}")
    if sum(r["shells"] != 1 for r in rows) > 20:
        print(f"  ... and {sum(r['shells'] != 1 for r in rows) - 20} more")
    if args.json:
        args.json.write_text(json.dumps({"manifold3d": m3d, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
