"""scanrl plan on meshes that are not Houses3K houses, in other units and up axes.

Default: the time to plan a mesh of about 10,000 faces with the default planner (views chosen for
the mesh) and with the shipped generalist (the goal: under 10 s), as ratios against planning the
Stanford Bunny the same way in the same run. With ``--compare OUT``: the five meshes (the bunny and
four made here) planned by the default planner, the generalist, the ceiling's exact search and
Circ-27, views and coverage (of the reachable surface) of each, written
to OUT/plan_meshes.md and .json with each one's path picture.
"""
from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from groundwork.machine import cpu_model
from scanrl.plan import plan_mesh, write_plan
from scanrl.targets import BUNNY_PATH


def made_meshes(d: Path) -> list[tuple[str, Path, str, str]]:
    """(name, file, units, up) of four buildings of other shapes, units and up axes."""
    out = []
    # an L-shaped block, in feet, z up
    wing_a = trimesh.creation.box((60, 25, 22))
    wing_b = trimesh.creation.box((25, 50, 22))
    wing_b.apply_translation((-17.5, 12.5, 0))
    out.append(("L-shaped block (ft, z up)", trimesh.boolean.union([wing_a, wing_b], engine="manifold"), "ft", "z"))
    # a tower on a hall, in millimetres, y up
    hall = trimesh.creation.box((14000, 6000, 9000))
    tower = trimesh.creation.box((4000, 14000, 4000))
    tower.apply_translation((4000, 4000, 0))
    out.append(("tower on a hall (mm, y up)", trimesh.boolean.union([hall, tower], engine="manifold"), "mm", "y"))
    # a silo: a cylinder with a dome, in inches, z up (fine: about 10,000 faces)
    silo = trimesh.creation.cylinder(radius=120, height=480, sections=512)
    silo.apply_translation((0, 0, 240))
    dome = trimesh.creation.icosphere(subdivisions=5, radius=120)
    dome.apply_translation((0, 0, 480))
    out.append(("silo with a dome (in, z up)", trimesh.boolean.union([silo, dome], engine="manifold"), "in", "z"))
    # a gate: a block with an arch through it, in centimetres, y up
    block = trimesh.creation.box((1200, 900, 400))
    arch = trimesh.creation.cylinder(radius=300, height=1200, sections=64)
    arch.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))   # its axis along y
    arch.apply_translation((0, 0, -200))   # through the block, its crown 1 m under the top
    out.append(("gate with an arch (cm, y up)", trimesh.boolean.difference([block, arch], engine="manifold"), "cm",
                "y"))
    files = []
    for name, mesh, units, up in out:
        if up == "y":   # the files are y up: turn the z-up shape over
            mesh = mesh.copy()
            mesh.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))
        path = d / (name.split(" (")[0].replace(" ", "_") + ".ply")
        mesh.export(path)
        files.append((name, path, units, up))
    return files


def houses_compare(out: Path, per_batch: int = 2) -> None:
    """The default planner's views on ``per_batch`` geometry test houses of each batch, in each
    batch's env, against the shipped exact ceiling: OUT/houses_views.md and .json."""
    from benchmark.scoring.ceilings import load_ceilings
    from benchmark.tracks import track_episodes
    from scanrl.env import ScanEnv
    from scanrl.view_selection import select_views

    exact = load_ceilings("geometry")
    rows = []
    for g in track_episodes("geometry", "discrete", 0):
        for h in list(g.houses)[::13][:per_batch]:
            env = ScanEnv(house=h, config=g.env)
            t = time.perf_counter()
            views = select_views(env, env.terminal_coverage, 50)
            sfm = select_views(env, env.terminal_coverage, 50, overlap=3)
            env.reset(seed=0)
            for p in views[1:]:
                env.visit(p)
            c = exact[h]
            rows.append({"house": h, "goal": env.terminal_coverage, "views": len(views), "views_overlap_3": len(sfm),
                         "coverage": round(env.coverage, 4), "solved": env.coverage > env.terminal_coverage,
                         "ceiling_views": None if c["fewest"] is None else c["fewest"] + 1,
                         "ceiling_proven": c["fewest_proven"], "seconds": round(time.perf_counter() - t, 2)})
            print(json.dumps(rows[-1]))
    out.mkdir(parents=True, exist_ok=True)
    (out / "houses_views.json").write_text(json.dumps({"cpu": cpu_model(), "rows": rows}, indent=1) + "\n")
    solved = sum(r["solved"] for r in rows)
    fewer = sum(r["ceiling_views"] is not None and r["views"] <= r["ceiling_views"] for r in rows)
    lines = ["# Views chosen for the mesh on Houses3K geometry test houses", "",
             f"{per_batch} houses a batch, each in its batch's env (goal: the batch's terminal coverage), planned by "
             "`scanrl.view_selection` for coverage alone (and, in views only, for 90% of the surface in 3 views) "
             "and set beside the shipped exact ceiling "
             "(`benchmark/ceilings/geometry.json`; its views are its steps plus the start view). "
             f"The goal is reached on {solved} of {len(rows)}, in no more views than the ceiling on {fewer}. "
             f"Made by `python perf/plan.py --houses {out}` ({cpu_model()}).",
             "", "| house | goal | views | coverage | views, overlap 3 | ceiling's views | s |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['house']} | {100 * r['goal']:g}% | {r['views']} | {100 * r['coverage']:.1f}% | "
                     f"{r['views_overlap_3']} | "
                     f"{r['ceiling_views']}{' (proven)' if r['ceiling_proven'] else ''} | {r['seconds']} |")
    (out / "houses_views.md").write_text("\n".join(lines) + "\n")


#: The planners set side by side on a mesh: (name, scanrl.plan.plan_mesh's arguments).
PLANNERS = (("views", {}), ("views_coverage", {"overlap": 1}), ("generalist", {"policy": "shipped"}),
            ("ceiling", {"baseline": "ceiling"}), ("circ27", {"baseline": "circ27"}))
#: Their names in a table.
LABELS = {"views": "views (default)", "views_coverage": "views, coverage alone", "generalist": "generalist",
          "ceiling": "ceiling", "circ27": "Circ-27"}


def shapes_compare(out: Path, count: int = 22, seed: int = 1, max_views: int = 50,
                   planners: tuple = PLANNERS) -> None:
    """Every planner of ``planners`` (the ceiling among them) on ``count`` shapes of ``seed``
    (:mod:`houses3k.shapes`, metres, z up), none of them trained on: OUT/plan_shapes.md and .json."""
    from houses3k.shapes.collection import generate_shapes

    manifest = generate_shapes(out / "shapes", count, seed=seed, progress=False)
    rows = []
    for s in manifest["shapes"]:
        row = {"shape": s["name"], "family": s["family"], "size_m": s["size_m"]}
        for who, kw in planners:
            t, p = timed(out / "shapes" / f"{s['name']}.obj", units="m", up="z", max_views=max_views, **kw)
            row[who] = {**figures(p, t), "proven": "proven" in p.planner}
            row["reachable_share"] = round(p.reachable_share, 4)
        rows.append(row)
        print(s["name"], s["family"], json.dumps({w: row[w]["views"] for w, _ in planners}), flush=True)
    shutil.rmtree(out / "shapes")
    (out / "plan_shapes.json").write_text(json.dumps({"cpu": cpu_model(), "seed": seed,
                                                      "shapes_hash": manifest["shapes_hash"], "rows": rows}, indent=1))
    lines = [f"# scanrl plan on {count} shapes that are not houses", "",
             f"Shapes 0-{count - 1} of seed {seed} (`houses3k shapes --seed {seed} --count {count}`, shapes hash "
             f"`{manifest['shapes_hash'][:16]}...`; no policy trained on any shape), each planned to 96% of its "
             f"reachable surface in at most {max_views} views by every planner, as in "
             f"[plan_meshes.md]({meshes_link(out)}). Made by `{made_by()}`{policy_named(planners)} "
             f"({cpu_model()}). Cells: the planner's own views (the start view included; distinct poses, so a "
             "policy's repeated poses are not counted), where the goal was not reached the coverage "
             "reached, and the views added after them for 90% of the surface in 3 views "
             "(`--overlap 3`, the default; the default planner plans for it itself).", "",
             "| shape | family | reachable | " + " | ".join(LABELS[w] for w, _ in planners)
             + " |",
             "|---|---|---|" + "---|" * len(planners)]
    for r in rows:
        cells = [f"{r[w]['views']}" + ("" if r[w]["solved"] else f" ({100 * r[w]['coverage']:.0f}%, not reached)")
                 + topped(r[w]) for w, _ in planners]
        lines.append(f"| {r['shape']} | {r['family']} | {100 * r['reachable_share']:.1f}% | "
                     + " | ".join(cells) + " |")
    lines += ["", _shapes_summary(rows, planners)]
    (out / "plan_shapes.md").write_text("\n".join(lines) + "\n")


def _shapes_summary(rows: list[dict], planners: tuple) -> str:
    """Per planner: the shapes whose goal it reached, and its mean views against the ceiling's."""
    parts = []
    for who, _ in planners:
        solved = [r for r in rows if r[who]["solved"]]
        both = [r for r in solved if r["ceiling"]["solved"]]
        ratio = np.mean([r[who]["views"] / r["ceiling"]["views"] for r in both]) if both else float("nan")
        part = f"{LABELS[who]}: {len(solved)} of {len(rows)} reached, {ratio:.2f}x the ceiling's views"
        if all(r[who]["overlap"] >= 3 for r in rows):   # a plan for coverage alone reports its 1-view share
            sfm = sum(r[who]["overlap_share"] >= 0.9 for r in rows)
            part += (f"; {sfm} of {len(rows)} with 90% of the surface in 3 views, in "
                     f"{np.mean([r[who]['views_with_overlap'] for r in rows]):.1f} views on average")
        parts.append(part)
    return ("Goal reached, and views against the ceiling's (the mean ratio over the shapes both reached; the "
            "ceiling is the fewest steps of the discrete env, which the default planner's free views can beat): "
            + "; ".join(parts) + ".")


def meshes_link(out: Path) -> str:
    """The link from ``out`` to docs/results/plan's meshes table."""
    import os

    return os.path.relpath(Path(__file__).resolve().parents[1] / "docs" / "results" / "plan" / "plan_meshes.md",
                           Path(out).resolve())


def policy_named(planners: tuple) -> str:
    """Where the generalist column plans with a policy file other than the shipped one: its name
    and digest (the file's path is this machine's)."""
    from scanrl.agents.policy_file import policy_digest

    given = [kw["policy"] for w, kw in planners if w == "generalist" and kw.get("policy") != "shipped"]
    if not given:
        return ""
    return f" (the generalist column: {Path(given[0]).name}, sha256 {policy_digest(Path(given[0]))[:12]}...)"


def made_by() -> str:
    """The command that made this run's tables, as it was given."""
    return shlex.join(["python", "perf/plan.py", *sys.argv[1:]])


def figures(p, seconds: float) -> dict:
    """A plan's figures in a table: the planner's own views, coverage and whether they reached the
    goal, then the views and the 3-view share after any top-up for overlap."""
    own = p.planner_views or len(p.poses)
    return {"views": own, "coverage": round(p.planner_coverage, 4), "solved": p.planner_solved,
            "views_with_overlap": len(p.poses), "final_coverage": round(p.coverage[-1], 4), "final_solved": p.solved,
            "overlap": p.overlap, "overlap_share": round(p.overlap_share, 4),
            "coverage_all_surface": round(p.final_coverage_all, 4), "planner": p.planner, "seconds": round(seconds, 1)}


def topped(r: dict) -> str:
    """`` (+N for overlap)`` where views were added after the planner's own."""
    extra = r["views_with_overlap"] - r["views"]
    return f" (+{extra} for overlap)" if extra else ""


def timed(path: Path, **kw) -> tuple[float, object]:
    t = time.perf_counter()
    plan = plan_mesh(path, **kw)
    return time.perf_counter() - t, plan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", type=Path, default=None, help="write the five meshes' comparison here")
    ap.add_argument("--max-views", type=int, default=50)
    ap.add_argument("--beam", type=int, default=300, help="the ceiling's beam width")
    ap.add_argument("--houses", type=Path, default=None,
                    help="instead: the default planner on 2 geometry test houses a batch, written here")
    ap.add_argument("--shapes", type=Path, default=None,
                    help="instead: every planner on 22 shapes of seed 1 (houses3k.shapes), written here")
    ap.add_argument("--policy", type=Path, default=None,
                    help="--shapes: the generalist column plans with this policy file, not the shipped one")
    ap.add_argument("--planners", default=",".join(w for w, _ in PLANNERS),
                    help="--shapes: the planners, comma-separated (the ceiling among them; default: all)")
    ns = ap.parse_args()
    if ns.houses is not None:
        houses_compare(ns.houses)
        return
    if ns.shapes is not None:
        wanted = ns.planners.split(",")
        planners = tuple((w, {"policy": str(ns.policy)} if w == "generalist" and ns.policy else kw)
                         for w, kw in PLANNERS if w in wanted)
        if "ceiling" not in wanted or len(planners) != len(wanted):
            ap.error(f"--planners: some of {', '.join(LABELS)}, the ceiling among them")
        shapes_compare(ns.shapes, max_views=ns.max_views, planners=planners)
        return
    work = Path(tempfile.mkdtemp())
    try:
        meshes = [("Stanford Bunny (m, y up)", BUNNY_PATH, "m", "y")] + made_meshes(work)
        silo = next(m for m in meshes if m[0].startswith("silo"))
        faces = len(trimesh.load(silo[1], force="mesh").faces)
        print(f"CPU: {cpu_model()}")
        for who, kw in (("views chosen for the mesh", {}), ("shipped generalist", {"policy": "shipped"})):
            plan_mesh(BUNNY_PATH, units="m", up="y", max_views=2, **kw)   # warm-up: numba and onnxruntime
            ref, _ = timed(BUNNY_PATH, units="m", up="y", max_views=ns.max_views, **kw)
            got, plan = timed(silo[1], units=silo[2], up=silo[3], max_views=ns.max_views, **kw)
            print(f"{silo[0]}, {faces:,} faces, {who}: {got:.1f} s for {len(plan.poses)} views "
                  f"({100 * plan.coverage[-1]:.1f}%); the bunny ({len(trimesh.load(BUNNY_PATH).faces):,} faces): "
                  f"{ref:.1f} s -> ratio {got / ref:.2f}x")
        if ns.compare is None:
            return
        rows = []
        for name, path, units, up in meshes:
            row = {"mesh": name}
            for who, kw in PLANNERS:   # only the ceiling searches, ns.beam wide
                s, p = timed(path, units=units, up=up, max_views=ns.max_views, beam=ns.beam, **kw)
                row[who] = figures(p, s)
                row["reachable_share"] = round(p.reachable_share, 4)
                if who in ("views", "generalist"):
                    pic = ns.compare / (path.stem + ("_views" if who == "views" else "") + ".png")
                    tmp = work / f"out_{path.stem}_{who}"
                    write_plan(p, tmp)
                    ns.compare.mkdir(parents=True, exist_ok=True)
                    shutil.copy(tmp / "path.png", pic)
            rows.append(row)
            print(name, json.dumps({k: v for k, v in row.items() if k != "mesh"}))
        ns.compare.mkdir(parents=True, exist_ok=True)
        (ns.compare / "plan_meshes.json").write_text(json.dumps({"cpu": cpu_model(), "rows": rows}, indent=1))
        lines = ["# scanrl plan on five meshes that are not Houses3K houses", "",
                 f"Views planned to 96% coverage of the reachable surface (the ground-truth points some pose can "
                 f"cover; at most {ns.max_views} views), and the coverage reached. Views: the default planner, "
                 f"views chosen for the mesh from a dense candidate set (`scanrl.view_selection`), also for 90% of "
                 f"the surface in 3 views (`--overlap 3`, the default), or for coverage alone (`--overlap 1`); "
                 f"the ceiling is "
                 f"the exact search "
                 f"of `scanrl.bounds` (the beam search of width {ns.beam} its incumbent), \"proven\" where it "
                 f"proved its views the fewest; \"+N for overlap\": the views added after a planner's own for "
                 f"90% of the surface in 3 views (`scanrl.view_selection.top_up`). Made by "
                 f"`{made_by()}` "
                 f"({cpu_model()}).", "",
                 "| mesh | reachable | views | views, coverage alone | generalist | ceiling | Circ-27 |",
                 "|---|---|---|---|---|---|---|"]
        for r in rows:
            cells = [f"{r[w]['views']} views, {100 * r[w]['coverage']:.1f}%"
                     + ("" if r[w]["solved"] else " (not reached)")
                     + (" (proven)" if w == "ceiling" and "proven" in r[w]["planner"] else "") + topped(r[w])
                     for w in ("views", "views_coverage", "generalist", "ceiling", "circ27")]
            lines.append(f"| {r['mesh']} | {100 * r['reachable_share']:.1f}% | " + " | ".join(cells) + " |")
        (ns.compare / "plan_meshes.md").write_text("\n".join(lines) + "\n")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
