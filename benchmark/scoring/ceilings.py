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

import numpy as np
from tqdm import tqdm

from benchmark.protocol import PROTOCOL_VERSION, Protocol
from benchmark.scoring.metrics import coverage_auc, final_coverage
from benchmark.tracks import hidden_ceilings_path, hidden_seed, track_episodes
from groundwork.atomic import write_text
from groundwork.executor import run_tasks
from groundwork.problems import PathProblem
from groundwork.seeding import rng_for
from houses3k.model.ids import parse_house_id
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


#: Random walks per house whose replay is set beside their union: how far the two coverage
#: models differ away from the goal too (the exact search sees the excess near it).
EXCESS_WALKS = 4


def house_exact(house: str, env: dict[str, Any], data_dir: str | None = None) -> dict[str, Any]:
    """``house``'s exact ceiling in the env ``env`` (:func:`scanrl.bounds.exact_fewest`, with the
    beam search of :data:`CEILING_BEAM` as its incumbent) and its reachable surface
    (:mod:`scanrl.visibility`): ``fewest`` (the proven fewest steps, or the best sequence found
    where unproven), ``fewest_lower``, ``fewest_proven``, ``path_free_bound`` (the fewest poses
    covering the goal if the camera could jump, start included), ``reachable_share`` (of the GT
    points) and the union-versus-replay excesses seen."""
    from scanrl.bounds import exact_fewest
    from scanrl.bounds.exact import SEARCH_VERSION
    from scanrl.config import EnvConfig
    from scanrl.env import ScanEnv

    cfg = EnvConfig.from_dict(env, f"{house} env")
    e = ScanEnv(house=house, config=cfg, data_dir=data_dir)
    e.reset(seed=0)
    goal = e.terminal_coverage
    rec: dict[str, Any] = {"house": house, "goal": goal, "search_version": SEARCH_VERSION,
                           "reachable_share": float(e.reachable().mean())}
    if goal < 1.0:
        b = exact_fewest(e, max_steps=cfg.max_steps, beam=CEILING_BEAM)
        rec.update({"fewest": b.upper, "fewest_lower": b.lower, "fewest_proven": b.proven,
                    "fewest_actions": b.actions, "fewest_replayed_coverage": b.replayed_coverage,
                    "path_free_bound": b.path_free_views, "margin": b.margin, "max_excess": b.max_excess,
                    "margin_held": b.margin_held, "search_nodes": b.nodes, "search_complete": b.search_complete})
        walks = _walk_excess(e, house, max(1, b.upper or cfg.max_steps))
    else:   # never reached: only the bound of views the whole reachable surface needs
        rec.update({"fewest": None, "fewest_lower": None, "fewest_proven": False,
                    "path_free_bound": _path_free(e, e.reachable())})
        walks = _walk_excess(e, house, 10)
    rec["walk_excess"] = walks
    return rec


def _path_free(e, points: np.ndarray) -> int | None:
    from scanrl.bounds.cover import fewest_views
    from scanrl.bounds.views import PoseGraph, view_masks

    graph = PoseGraph(e.cfg)
    seen = view_masks(e)
    masks = np.stack([seen(p) for p in graph.poses]) & points[None, :]
    views, _ = fewest_views(masks, int(points.sum()), graph.start)
    e.reset(seed=0)
    return views


def _walk_excess(e, house: str, steps: int) -> list[float]:
    """Replayed minus union coverage of :data:`EXCESS_WALKS` random walks of ``steps`` moves."""
    from scanrl.bounds.views import view_masks

    rng = rng_for("ceiling-walks", house)
    walks = [rng.integers(0, 6, size=steps).tolist() for _ in range(EXCESS_WALKS)]
    out = []
    seen = view_masks(e)   # fuses into the env's grid: each walk's replay is read before
    for acts in walks:
        e.reset(seed=0)
        poses = [e.pose]
        for a in acts:
            e.step(int(a))
            poses.append(e.pose)
        replayed = e.coverage
        union = float(np.logical_or.reduce([seen(p) for p in poses]).mean())
        out.append(round(replayed - union, 6))
    e.reset(seed=0)
    return out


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


def _track_envs(track: str, max_houses: int, protocol: Protocol) -> list[tuple[str, dict[str, Any], str]]:
    """(house, env as a dict, env tag) of every house of ``track``."""
    out = []
    for group in track_episodes(track, "discrete", max_houses, protocol):
        env = {k: v for k, v in dataclasses.asdict(group.env).items() if v is not None}
        tag = hashlib.sha256(json.dumps(env, sort_keys=True).encode()).hexdigest()[:10]
        out.extend((h, env, tag) for h in group.houses)
    return out


def compute_exact(track: str, out: str | Path, workers: int = 0, executor: str = "local",
                  ray_address: str | None = None, max_houses: int = 0, data_dir: str | None = None,
                  progress: bool = True) -> dict[str, Any]:
    """Every house's :func:`house_exact` on ``track``, each cached in ``out/exact/`` as it
    finishes (a rerun does only the rest); returns the track's document, written to
    ``out/{track}-exact.json`` with its summary (houses proven, bounded, the excesses seen)."""
    from scanrl.bounds.exact import SEARCH_VERSION

    protocol = Protocol()
    out = Path(out)
    key = {**_key(track, CEILING_BEAM), "search": "exact", "search_version": SEARCH_VERSION}
    got, tasks, paths = {}, [], {}
    for h, env, tag in _track_envs(track, max_houses, protocol):
        path = paths[h] = out / "exact" / f"{h}-{key['dataset_hash'][:16]}-e{tag}.json"
        cached = json.loads(path.read_text()) if path.exists() else None
        if cached is not None and cached.get("search_version") == SEARCH_VERSION:
            got[h] = cached
        else:
            tasks.append((h, env, data_dir))
    bar = tqdm(total=len(tasks) + len(got), initial=len(got), desc=f"exact ceiling {track}", unit="house",
               disable=not progress)
    for task, res in run_tasks(house_exact, tasks, workers, executor, ray_address):
        got[task[0]] = res
        write_text(paths[task[0]], json.dumps(res) + "\n")
        bar.update()
    bar.close()
    try:
        beam = load_ceilings(track)
    except CeilingError:   # none shipped (the hidden track): no comparison
        beam = None
    doc = {**key, "summary": exact_summary(got, beam), "houses": {h: got[h] for h in sorted(got)}}
    write_text(out / f"{track}-exact.json", json.dumps(doc, indent=1) + "\n")
    return doc


def exact_summary(houses: dict[str, dict[str, Any]], beam: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """A track's exact ceilings in a few numbers: houses proven and left bounded, the reachable
    share's minimum and mean, the union-versus-replay excess (the exact searches' and the random
    walks'), and per batch the reachable share and, given the beam search's ceilings ``beam``,
    the houses whose fewest steps the exact search lowered."""
    rows = list(houses.values())
    searched = [r for r in rows if r["goal"] < 1.0]
    walks = [x for r in rows for x in r.get("walk_excess", [])]
    out = {"houses": len(rows), "searched": len(searched),
           "proven": sum(bool(r["fewest_proven"]) for r in searched),
           "unreached": sum(r["fewest"] is None for r in searched),
           "reachable_share_min": min((r["reachable_share"] for r in rows), default=None),
           "reachable_share_mean": float(np.mean([r["reachable_share"] for r in rows])) if rows else None,
           "search_max_excess": max((r["max_excess"] for r in searched), default=None),
           "walk_excess_min": min(walks, default=None), "walk_excess_max": max(walks, default=None)}
    by_batch: dict[int, list[dict[str, Any]]] = {}
    for r in rows:
        by_batch.setdefault(parse_house_id(r["house"]).batch, []).append(r)
    out["by_batch"] = {str(b): _batch_summary(rs, beam) for b, rs in sorted(by_batch.items())}
    return out


def _batch_summary(rows: list[dict[str, Any]], beam: dict[str, dict[str, Any]] | None) -> dict[str, Any]:
    share = [r["reachable_share"] for r in rows]
    d = {"houses": len(rows), "goal": rows[0]["goal"], "reachable_share_min": min(share),
         "reachable_share_mean": float(np.mean(share)),
         # a goal of 1 is never passed by design (the gennbv track runs to its horizon): not counted
         "goal_out_of_reach": sum(r["goal"] < 1.0 and x <= r["goal"] for x, r in zip(share, rows, strict=True))}
    if beam is not None:
        lowered = [r["house"] for r in rows if r["fewest"] is not None and r["house"] in beam
                   and beam[r["house"]].get("fewest") is not None and r["fewest"] < beam[r["house"]]["fewest"]]
        d["fewer_than_the_beam"] = lowered
    return d


def load_ceilings(track: str, path: str | Path | None = None, beam: int = CEILING_BEAM) -> dict[str, dict]:
    """The ceilings of ``track`` by house (default: the file the package ships); a CeilingError
    for a missing file or one made for another dataset, protocol or beam."""
    p = Path(path) if path else (hidden_ceilings_path() if track == "hidden" else CEILING_DIR / f"{track}.json")
    hint = f" --out {p.parent}" if track == "hidden" else ""
    return _read_ceilings(p, _key(track, beam), f"ceilings for the {track} track",
                          f"benchmark ceiling --track {track}{hint}", f"benchmark ceiling --track {track}")


def load_exact_ceilings(track: str, path: str | Path | None = None) -> dict[str, dict]:
    """The exact ceilings of ``track`` by house (default: the file the package ships,
    ``benchmark/ceilings/{track}-exact.json``); a CeilingError for a missing file or one made for
    another dataset, protocol or search version."""
    from scanrl.bounds.exact import SEARCH_VERSION

    p = Path(path) if path else CEILING_DIR / f"{track}-exact.json"
    want = {**_key(track, CEILING_BEAM), "search": "exact", "search_version": SEARCH_VERSION}
    return _read_ceilings(p, want, f"exact ceilings for the {track} track",
                          f"benchmark ceiling --track {track} --exact")


def _read_ceilings(p: Path, want: dict[str, Any], what: str, command: str, again: str | None = None) -> dict[str, dict]:
    """The houses of the ceiling file ``p`` whose key holds ``want``; a CeilingError for a missing
    file (naming ``command``, which makes it), bad JSON or another key (naming ``again``, by
    default ``command``)."""
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise CeilingError(p, f"no {what} ({command})") from None
    except json.JSONDecodeError as exc:
        raise CeilingError(p, f"not a ceiling file (bad JSON: {exc})") from None
    for k, v in want.items():
        if doc.get(k) != v:
            raise CeilingError(p, f"made for {k} {doc.get(k)!r}, not {v!r}: compute them again ({again or command})")
    return doc["houses"]
