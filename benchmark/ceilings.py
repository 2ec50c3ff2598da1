"""The ceiling of every house of a track: the best any discrete policy can do there, found by the
beam searches of :mod:`scanrl.bounds`, every sequence replayed in the env.

For each house:

- ``fewest``: the fewest steps to the house's terminal coverage. A sequence whose estimated
  coverage passes the goal but whose replay does not is not taken: the search goes on to a longer
  length (``replay_misses`` counts how often). None where no sequence reaches the goal within
  the protocol's step limit (the GenNBV track, which never stops early).
- ``auc_30``, ``coverage_5``, ``coverage_10``: the AUC over the protocol's horizon and the coverage
  after 5 and 10 steps of the sequence with the largest running area, replayed.

``benchmark ceiling --track T`` writes one JSON a track (under ``benchmark/ceilings/``; the hidden
track's stays with the operator), keyed by the dataset hash, the protocol version and the beam
width. :func:`load_ceilings` refuses a file made for another dataset or protocol.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from importlib import resources
from pathlib import Path
from typing import Any

from tqdm import tqdm

from benchmark.metrics import coverage_auc, final_coverage
from benchmark.protocol import PROTOCOL_VERSION, Protocol
from benchmark.tracks import track_episodes
from houses3k.core.atomic import write_text
from houses3k.core.executor import run_tasks
from houses3k.core.problems import PathProblem
from houses3k.core.release import RELEASED_DATASET

#: The beam width of the ceiling's searches: part of the protocol (a wider beam finds more).
CEILING_BEAM = 300
#: Lengths a replay miss may push the fewest-steps search on before the house is left at None.
MAX_REPLAY_MISSES = 3
CEILING_DIR = Path(str(resources.files("benchmark") / "ceilings"))


class CeilingError(PathProblem):
    """A ceiling file that cannot be used: its path and the problem."""


def house_ceiling(house: str, env: dict[str, Any], horizon: int, beam: int = CEILING_BEAM,
                  data_dir: str | None = None) -> dict[str, Any]:
    """The ceiling of ``house`` in the env ``env`` (an EnvConfig as a dict)."""
    from scanrl.bounds import best_running_area, fewest_steps
    from scanrl.config import EnvConfig
    from scanrl.env import ScanEnv

    cfg = EnvConfig.from_dict(env, f"{house} env")
    e = ScanEnv(house=house, config=cfg, data_dir=data_dir)
    e.reset(seed=0)
    goal = e.terminal_coverage
    fewest, actions, replayed, misses = None, [], None, 0
    if goal < 1.0:
        aim = goal
        while misses <= MAX_REPLAY_MISSES:
            b = fewest_steps(e, goal=aim, max_steps=cfg.max_steps, beam=beam)
            if b.steps is None:
                break
            if b.replayed_coverage > goal:
                fewest, actions, replayed = b.steps, b.actions, b.replayed_coverage
                break
            misses += 1
            aim = b.union_coverage   # passed by an estimate the replay did not bear out: ask for more
    best = best_running_area(e, steps=horizon, beam=beam)
    e.reset(seed=0)
    for a in best:
        _, _, terminated, truncated, _ = e.step(a)
        if terminated or truncated:
            break
    curve = list(e.coverage_curve)
    return {"house": house, "goal": goal, "fewest": fewest, "fewest_actions": actions,
            "fewest_replayed_coverage": replayed, "replay_misses": misses, "area_actions": best,
            "auc_30": coverage_auc(curve, horizon), "coverage_5": final_coverage(curve, 5),
            "coverage_10": final_coverage(curve, 10)}


def _key(track: str, beam: int) -> dict[str, Any]:
    return {"track": track, "dataset_hash": RELEASED_DATASET["dataset_hash"], "protocol_version": PROTOCOL_VERSION,
            "beam": beam}


def compute_ceilings(track: str, out: str | Path, beam: int = CEILING_BEAM, workers: int = 0,
                     executor: str = "local", ray_address: str | None = None, max_houses: int = 0,
                     data_dir: str | None = None, progress: bool = True) -> dict[str, Any]:
    """Every house's ceiling on ``track``, each cached in ``out/houses/`` as it finishes (a rerun
    does only the rest); returns the track's document (written to ``out/{track}.json``)."""
    protocol = Protocol()
    out = Path(out)
    key = _key(track, beam)
    cache = out / "houses"
    tasks, got, paths = [], {}, {}
    for group in track_episodes(track, "discrete", max_houses, protocol):
        env = {k: v for k, v in dataclasses.asdict(group.env).items() if v is not None}
        # a house's ceiling depends on the env it is scanned in (the same house has another goal
        # and step limit on another track): the cache names it
        env_tag = hashlib.sha256(json.dumps(env, sort_keys=True).encode()).hexdigest()[:10]
        tag = f"{key['dataset_hash'][:16]}-p{PROTOCOL_VERSION}-b{beam}-e{env_tag}-h{protocol.horizon}"
        for h in group.houses:
            path = paths[h] = cache / f"{h}-{tag}.json"
            if path.exists():
                got[h] = json.loads(path.read_text())
            else:
                tasks.append((h, env, protocol.horizon, beam, data_dir))
    bar = tqdm(total=len(tasks) + len(got), initial=len(got), desc=f"ceiling {track}", unit="house",
               disable=not progress)
    for task, res in run_tasks(house_ceiling, tasks, workers, executor, ray_address):
        write_text(paths[task[0]], json.dumps(res) + "\n")
        got[task[0]] = res
        bar.update()
    bar.close()
    doc = {**key, "houses": {h: got[h] for h in sorted(got)},
           "replay_misses": sum(r["replay_misses"] for r in got.values())}
    write_text(out / f"{track}.json", json.dumps(doc, indent=1) + "\n")
    return doc


def load_ceilings(track: str, path: str | Path | None = None, beam: int = CEILING_BEAM) -> dict[str, dict]:
    """The ceilings of ``track`` by house (default: the file the package ships); a CeilingError
    for a missing file or one made for another dataset, protocol or beam."""
    p = Path(path) if path else CEILING_DIR / f"{track}.json"
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise CeilingError(p, f"no ceilings for the {track} track (benchmark ceiling --track {track})") from None
    except json.JSONDecodeError as exc:
        raise CeilingError(p, f"not a ceiling file (bad JSON: {exc})") from None
    want = _key(track, beam)
    for k, v in want.items():
        if doc.get(k) != v:
            raise CeilingError(p, f"made for {k} {doc.get(k)!r}, not {v!r}: compute them again "
                                  f"(benchmark ceiling --track {track})")
    return doc["houses"]
