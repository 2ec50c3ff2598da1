"""The ceiling of every house of a track: the best any discrete policy can do there, found by the
beam searches of :mod:`scanrl.bounds`, every sequence replayed in the env.

For each house:

- ``fewest``: the fewest steps to the house's terminal coverage. A sequence whose estimated
  coverage passes the goal but whose replay does not is not taken: the search goes on to a longer
  length (``replay_misses`` counts how often). None where no sequence reaches the goal within
  the protocol's step limit (the GenNBV track, which never stops early).
- ``auc_30``, ``coverage_5``, ``coverage_10``: the AUC over the protocol's horizon and the coverage
  after 5 and 10 steps of the sequence with the largest running area, replayed.
- ``random_auc_30``: the random policy's AUC on the house, with the seed the track scores it
  with (the protocol's evaluation seed plus the house's place in its group): the 0 of the
  normalized AUC, as the ceiling's ``auc_30`` is its 100.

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

from benchmark.protocol import PROTOCOL_VERSION, Protocol
from benchmark.scoring.metrics import coverage_auc, final_coverage
from benchmark.tracks import hidden_ceilings_path, hidden_seed, track_episodes
from groundwork.atomic import write_text
from groundwork.executor import run_tasks
from groundwork.problems import PathProblem
from houses3k.release import RELEASED_DATASET

#: The beam width of the ceiling's searches: part of the protocol (a wider beam finds more).
CEILING_BEAM = 300
#: Lengths a replay miss may push the fewest-steps search on before the house is left at None.
MAX_REPLAY_MISSES = 3
CEILING_DIR = Path(str(resources.files("benchmark") / "ceilings"))


class CeilingError(PathProblem):
    """A ceiling file that cannot be used: its path and the problem."""


def house_ceiling(house: str, env: dict[str, Any], horizon: int, beam: int = CEILING_BEAM,
                  data_dir: str | None = None, random_seed: int = 0) -> dict[str, Any]:
    """The ceiling of ``house`` in the env ``env`` (an EnvConfig as a dict); ``random_seed``: the
    seed of the random policy's episode."""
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
            "coverage_10": final_coverage(curve, 10), **_random_auc(e, house, horizon, random_seed)}


def _random_auc(e, house: str, horizon: int, seed: int) -> dict[str, Any]:
    from scanrl.baselines import run_episode

    rnd = run_episode(e, "random", seed=seed, house=house)
    return {"random_seed": seed, "random_auc_30": coverage_auc(rnd.coverage, horizon)}


def random_auc(house: str, env: dict[str, Any], horizon: int, data_dir: str | None = None,
               seed: int = 0) -> dict[str, Any]:
    """The random policy's part of a ceiling alone: for a house whose searches are cached from
    before it was part of one."""
    from scanrl.config import EnvConfig
    from scanrl.env import ScanEnv

    e = ScanEnv(house=house, config=EnvConfig.from_dict(env, f"{house} env"), data_dir=data_dir)
    return {"house": house, **_random_auc(e, house, horizon, seed)}


def _key(track: str, beam: int) -> dict[str, Any]:
    key = {"track": track, "dataset_hash": RELEASED_DATASET["dataset_hash"], "protocol_version": PROTOCOL_VERSION,
           "beam": beam}
    if track == "hidden":
        # the hidden houses come from the operator's seed: a file for another seed is refused
        # (its digest, not the seed, is written)
        key["hidden_seed_digest"] = hashlib.sha256(str(hidden_seed()).encode()).hexdigest()[:16]
    return key


def compute_ceilings(track: str, out: str | Path, beam: int = CEILING_BEAM, workers: int = 0,
                     executor: str = "local", ray_address: str | None = None, max_houses: int = 0,
                     data_dir: str | None = None, progress: bool = True) -> dict[str, Any]:
    """Every house's ceiling on ``track``, each cached in ``out/houses/`` as it finishes (a rerun
    does only the rest); returns the track's document (written to ``out/{track}.json``)."""
    protocol = Protocol()
    out = Path(out)
    key = _key(track, beam)
    cache = out / "houses"
    tasks, partial, got, paths = [], [], {}, {}
    for group in track_episodes(track, "discrete", max_houses, protocol):
        env = {k: v for k, v in dataclasses.asdict(group.env).items() if v is not None}
        # a house's searches depend on the dataset, the env it is scanned in (the same house has
        # another goal and step limit on another track), the beam and the horizon: the cache names
        # them all, and nothing else (a protocol that leaves them alone reuses them)
        env_tag = hashlib.sha256(json.dumps(env, sort_keys=True).encode()).hexdigest()[:10]
        tag = f"{key['dataset_hash'][:16]}-b{beam}-e{env_tag}-h{protocol.horizon}"
        for i, h in enumerate(group.houses):
            path = paths[h] = cache / f"{h}-{tag}.json"
            seed = protocol.eval_seed + i
            if path.exists():
                got[h] = json.loads(path.read_text())
                if got[h].get("random_seed") != seed:   # searched before the random policy was part of it
                    partial.append((h, env, protocol.horizon, data_dir, seed))
            else:
                tasks.append((h, env, protocol.horizon, beam, data_dir, seed))
    bar = tqdm(total=len(tasks) + len(got), initial=len(got) - len(partial), desc=f"ceiling {track}",
               unit="house", disable=not progress)
    for fn, todo in ((random_auc, partial), (house_ceiling, tasks)):
        for task, res in run_tasks(fn, todo, workers, executor, ray_address):
            got[task[0]] = {**got.get(task[0], {}), **res}
            write_text(paths[task[0]], json.dumps(got[task[0]]) + "\n")
            bar.update()
    bar.close()
    doc = {**key, "houses": {h: got[h] for h in sorted(got)},
           "replay_misses": sum(r["replay_misses"] for r in got.values())}
    write_text(out / f"{track}.json", json.dumps(doc, indent=1) + "\n")
    return doc


def load_ceilings(track: str, path: str | Path | None = None, beam: int = CEILING_BEAM) -> dict[str, dict]:
    """The ceilings of ``track`` by house (default: the file the package ships); a CeilingError
    for a missing file or one made for another dataset, protocol or beam."""
    p = Path(path) if path else (hidden_ceilings_path() if track == "hidden" else CEILING_DIR / f"{track}.json")
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        hint = f" --out {p.parent}" if track == "hidden" else ""
        raise CeilingError(p, f"no ceilings for the {track} track (benchmark ceiling --track {track}{hint})") from None
    except json.JSONDecodeError as exc:
        raise CeilingError(p, f"not a ceiling file (bad JSON: {exc})") from None
    want = _key(track, beam)
    for k, v in want.items():
        if doc.get(k) != v:
            raise CeilingError(p, f"made for {k} {doc.get(k)!r}, not {v!r}: compute them again "
                                  f"(benchmark ceiling --track {track})")
    return doc["houses"]
