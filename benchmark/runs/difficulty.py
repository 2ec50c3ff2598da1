"""``benchmark difficulty``: how hard each batch's houses are to scan, without any learning.

For ``houses`` houses a batch, drawn from a dataset seed of the caller's (so no split file is
involved and the houses are built in memory), it runs the geometry split's evaluation env
(terminal coverage of that batch, 50 steps) with the 27-step circular path, the greedy coverage
oracle and the information-gain planner, and records the steps each needs to reach the terminal
coverage (none where it does not within its budget), and the coverage of fusing every pose of
the discrete grid (the most any policy can see). Each house is one JSON file under ``OUT/houses/``
(a rerun skips it); ``OUT/difficulty.json`` and ``OUT/difficulty.md`` hold the per-batch table.
"""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from benchmark.protocol import Protocol
from groundwork.atomic import write_text
from groundwork.executor import run_tasks
from houses3k.export.house_files import dumps
from houses3k.model.ids import HouseId
from houses3k.version import GENERATOR_VERSION
from scanrl.baselines import run_episode
from scanrl.env import ScanEnv
from scanrl.experiments.compute import best_reachable_coverage

#: The planners timed, in the table's order.
PLANNERS = ("circ27", "oracle", "infogain")


def pick_houses(batch: int, houses: int, seed: int) -> list[str]:
    """``houses`` geometries of ``batch`` spread over its 50 (set A, whose texture does not matter
    to coverage)."""
    numbers = np.linspace(1, 50, houses).round().astype(int) if houses > 1 else np.array([1])
    return [str(HouseId(batch, "A", int(n))) for n in numbers]


def house_difficulty(house: str, batch: int, seed: int) -> dict[str, Any]:
    """The steps each of :data:`PLANNERS` needs on ``house`` (None: not within its budget) and
    the full-grid coverage, in the geometry split's evaluation env of ``batch``."""
    cfg = replace(Protocol().env_config("geometry", batch), seed=seed)
    env = ScanEnv(house=house, config=cfg)
    out: dict[str, Any] = {"house": house, "batch": batch, "seed": seed,
                           "terminal_coverage": cfg.terminal_coverage}
    for name in PLANNERS:
        r = run_episode(env, name, seed=0)
        out[name] = {"steps": r.steps if r.solved else None, "final_coverage": round(r.final_coverage, 4)}
    out["grid_coverage"] = round(best_reachable_coverage(env), 4)
    return out


def summarise(rows: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
    """Per batch: houses, and per planner the houses solved and the range and mean of their steps;
    the full-grid coverage's range."""
    table: dict[int, dict[str, Any]] = {}
    for b in sorted({r["batch"] for r in rows}):
        rs = [r for r in rows if r["batch"] == b]
        entry: dict[str, Any] = {"houses": len(rs), "terminal_coverage": rs[0]["terminal_coverage"]}
        for name in PLANNERS:
            steps = [r[name]["steps"] for r in rs if r[name]["steps"] is not None]
            entry[name] = {"solved": len(steps), "min": min(steps, default=None), "max": max(steps, default=None),
                           "mean": round(float(np.mean(steps)), 2) if steps else None}
        grid = [r["grid_coverage"] for r in rs]
        entry["grid_coverage"] = [min(grid), max(grid)]
        table[b] = entry
    return table


def _cell(p: dict[str, Any], n: int) -> str:
    if not p["solved"]:
        return f"0/{n}"
    span = f"{p['min']}" if p["min"] == p["max"] else f"{p['min']}-{p['max']}"
    return f"{p['solved']}/{n}: {span} (mean {p['mean']:.1f})"


def markdown(table: dict[int, dict[str, Any]], meta: dict[str, Any]) -> str:
    lines = [f"# Scan difficulty per batch (generator {meta['generator_version']}, dataset seed {meta['seed']})", "",
             "Steps to the batch's terminal coverage in the geometry split's evaluation env: houses solved, the "
             "range and mean of their steps. Circ-27 has 27 steps, the others 50. Grid: coverage after fusing "
             "every pose of the discrete grid.", "",
             "| batch | houses | terminal | Circ-27 | oracle | information gain | grid coverage |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for b, e in table.items():
        n = e["houses"]
        g0, g1 = e["grid_coverage"]
        lines.append(f"| {b} | {n} | {100 * e['terminal_coverage']:.1f}% | {_cell(e['circ27'], n)} | "
                     f"{_cell(e['oracle'], n)} | {_cell(e['infogain'], n)} | {100 * g0:.1f}-{100 * g1:.1f}% |")
    return "\n".join(lines) + "\n"


def difficulty(out: str | Path, batches: list[int], houses: int = 4, seed: int = 7, workers: int = 0,
               progress: bool = True) -> dict[int, dict[str, Any]]:
    """Measure ``houses`` houses of each of ``batches`` (dataset ``seed``); returns the table."""
    if houses < 1:
        raise ValueError(f"houses must be >= 1, got {houses}")
    out = Path(out)
    done_dir = out / "houses"
    done_dir.mkdir(parents=True, exist_ok=True)
    rows, tasks = [], []
    for b in batches:
        for h in pick_houses(b, houses, seed):
            path = done_dir / f"{h}-seed{seed}-{GENERATOR_VERSION}.json"
            if path.exists():
                rows.append(json.loads(path.read_text()))
            else:
                tasks.append((h, b, seed))
    bar = tqdm(total=len(rows) + len(tasks), initial=len(rows), desc="benchmark difficulty", unit="house",
               disable=not progress)
    for (h, _, _), res in run_tasks(house_difficulty, tasks, workers):
        write_text(done_dir / f"{h}-seed{seed}-{GENERATOR_VERSION}.json", dumps(res))
        rows.append(res)
        bar.update()
    bar.close()
    table = summarise(rows)
    meta = {"generator_version": GENERATOR_VERSION, "seed": seed, "houses_per_batch": houses}
    write_text(out / "difficulty.json", dumps({**meta, "batches": {str(b): e for b, e in table.items()},
                                               "houses": sorted(rows, key=lambda r: r["house"])}))
    write_text(out / "difficulty.md", markdown(table, meta))
    return table
