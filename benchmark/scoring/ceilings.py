"""The ceiling of every house of a track: the best any discrete policy can do there, found by the
searches of :mod:`scanrl.bounds`, every sequence replayed in the env.

For each house (:func:`ceiling_record`), from the exact search (:func:`house_exact`):

- ``fewest``: the fewest steps to the house's terminal coverage, proven (``fewest_proven``) or,
  where the search stopped short, the best sequence found, with ``fewest_lower`` its proven lower
  bound; a sequence counts only if its replay in the env passes the goal. None where no sequence
  reaches the goal (the GenNBV track, which never stops early).
- ``path_free_bound``: the fewest poses of the pose set that cover the goal, moves ignored;
  ``reachable_share``: the share of the ground truth some pose sees.

and from the beam searches of width :data:`CEILING_BEAM` (:func:`house_ceiling`):

- ``auc_30``, ``coverage_5``, ``coverage_10``: the AUC over the protocol's horizon and the coverage
  after 5 and 10 steps of the sequence with the largest running area, replayed.
- ``random_auc_30``: the random policy's AUC on the house, with the seed the track scores it
  with (the protocol's evaluation seed plus the house's place in its group): the 0 of the
  normalized AUC, as the ceiling's ``auc_30`` is its 100.
- ``beam_fewest``: the beam search's fewest steps (protocol 2 scored against it), for comparison.

``benchmark ceiling --track T`` writes one JSON a track (under ``benchmark/ceilings/``; the hidden
and outside tracks' stay with the operator), keyed by the dataset hash, the protocol version, the beam width
and the exact search's version. :func:`load_ceilings` refuses a file made for another.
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
from benchmark.scoring.intervals import stratum
from benchmark.scoring.metrics import coverage_auc, final_coverage
from benchmark.tracks import OPERATOR_TRACKS, operator_ceilings_path, operator_seed, track_episodes
from groundwork.atomic import write_text
from groundwork.executor import run_tasks
from groundwork.problems import PathProblem
from groundwork.seeding import rng_for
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
    from scanrl.bounds.exact import SEARCH_VERSION

    key = {"track": track, "dataset_hash": RELEASED_DATASET["dataset_hash"], "protocol_version": PROTOCOL_VERSION,
           "beam": beam, "search": "exact", "search_version": SEARCH_VERSION}
    if track in OPERATOR_TRACKS:
        # the track's targets come from the operator's seed: a file for another seed is refused
        # (its digest, not the seed, is written)
        key[f"{track}_seed_digest"] = hashlib.sha256(str(operator_seed(track)).encode()).hexdigest()[:16]
    return key


def compute_ceilings(track: str, out: str | Path, beam: int = CEILING_BEAM, workers: int = 0,
                     executor: str = "local", ray_address: str | None = None, max_houses: int = 0,
                     data_dir: str | None = None, progress: bool = True) -> dict[str, Any]:
    """Every house's ceiling on ``track`` under the current protocol: the beam searches'
    (:func:`house_ceiling`: the running area, the random policy's AUC, the beam's fewest steps)
    and the exact search's (:func:`house_exact`: the proven fewest steps, the path-free bound, the
    reachable share), one record a house (:func:`ceiling_record`). Each house's two parts are
    cached as they finish (``out/houses/``, ``out/exact/``: a rerun does only the rest); returns
    the track's document (written to ``out/{track}.json``) with its :func:`exact_summary`."""
    protocol = Protocol()
    out = Path(out)
    key = _key(track, beam)
    houses = _track_envs(track, max_houses, protocol)
    beams = _beam_records(track, houses, out / "houses", key["dataset_hash"], beam, protocol, data_dir,
                          (workers, executor, ray_address), progress)
    exact = _exact_records(track, houses, out / "exact", key["dataset_hash"], data_dir,
                           (workers, executor, ray_address), progress)
    merged = {h: ceiling_record(beams[h], exact[h]) for h in sorted(beams)}
    doc = {**key, "summary": exact_summary(merged),
           "replay_misses": sum(r["beam_replay_misses"] for r in merged.values()), "houses": merged}
    write_text(out / f"{track}.json", json.dumps(doc, indent=1) + "\n")
    return doc


#: The beam search's answer to the fewest-steps question, kept under ``beam_`` in a ceiling
#: record (the exact search's answers the question).
BEAM_FEWEST = ("fewest", "fewest_actions", "fewest_replayed_coverage", "replay_misses")


def ceiling_record(beam: dict[str, Any], exact: dict[str, Any]) -> dict[str, Any]:
    """One house's ceiling: its beam searches' record (:func:`house_ceiling`, whose fewest-steps
    fields become ``beam_fewest`` and the like) and its exact search's (:func:`house_exact`, whose
    ``fewest`` the house is scored against). A ValueError if the two were made for different goals."""
    if beam["house"] != exact["house"] or beam["goal"] != exact["goal"]:
        raise ValueError(f"{beam['house']}: beam and exact records of different houses or goals "
                         f"({exact['house']}, goal {beam['goal']} against {exact['goal']})")
    rec = {k: v for k, v in beam.items() if k not in BEAM_FEWEST}
    rec.update({f"beam_{k}": beam.get(k) for k in BEAM_FEWEST})
    rec.update(exact)
    return rec


#: How the searches run: (workers, executor, Ray address), as :func:`groundwork.executor.run_tasks` takes them.
Runner = tuple[int, str, str | None]


def _beam_records(track: str, houses: list[tuple[str, dict[str, Any], str, int]], cache: Path, dataset_hash: str,
                  beam: int, protocol: Protocol, data_dir: str | None, runner: Runner,
                  progress: bool) -> dict[str, dict[str, Any]]:
    """Every house's :func:`house_ceiling`, read from ``cache`` or searched (and cached)."""
    tasks, partial, got, paths = [], [], {}, {}
    for h, env, env_tag, seed in houses:
        # a house's searches depend on the dataset, the env it is scanned in (the same house has
        # another goal and step limit on another track), the beam and the horizon: the cache names
        # them all, and nothing else (a protocol that leaves them alone reuses them)
        path = paths[h] = cache / f"{h}-{dataset_hash[:16]}-b{beam}-e{env_tag}-h{protocol.horizon}.json"
        if path.exists():
            got[h] = json.loads(path.read_text())
            if got[h].get("random_seed") != seed:   # searched before the random policy was part of it
                partial.append((h, env, protocol.horizon, data_dir, seed))
        else:
            tasks.append((h, env, protocol.horizon, beam, data_dir, seed))
    bar = tqdm(total=len(tasks) + len(got), initial=len(got) - len(partial), desc=f"beam ceiling {track}",
               unit="house", disable=not progress)
    for fn, todo in ((random_auc, partial), (house_ceiling, tasks)):
        for task, res in run_tasks(fn, todo, *runner):
            got[task[0]] = {**got.get(task[0], {}), **res}
            write_text(paths[task[0]], json.dumps(got[task[0]]) + "\n")
            bar.update()
    bar.close()
    return got


def _track_envs(track: str, max_houses: int, protocol: Protocol) -> list[tuple[str, dict[str, Any], str, int]]:
    """(house, env as a dict, env tag, random policy's seed) of every house of ``track``: the seed
    is the protocol's evaluation seed plus the house's place in its group, as the track scores it."""
    out = []
    for group in track_episodes(track, "discrete", max_houses, protocol):
        env = {k: v for k, v in dataclasses.asdict(group.env).items() if v is not None}
        tag = hashlib.sha256(json.dumps(env, sort_keys=True).encode()).hexdigest()[:10]
        out.extend((h, env, tag, protocol.eval_seed + i) for i, h in enumerate(group.houses))
    return out


def _exact_records(track: str, houses: list[tuple[str, dict[str, Any], str, int]], cache: Path, dataset_hash: str,
                   data_dir: str | None, runner: Runner, progress: bool) -> dict[str, dict[str, Any]]:
    """Every house's :func:`house_exact`, read from ``cache`` (if made by this search version) or
    searched (and cached)."""
    from scanrl.bounds.exact import SEARCH_VERSION

    got, tasks, paths = {}, [], {}
    for h, env, tag, _ in houses:
        path = paths[h] = cache / f"{h}-{dataset_hash[:16]}-e{tag}.json"
        cached = json.loads(path.read_text()) if path.exists() else None
        if cached is not None and cached.get("search_version") == SEARCH_VERSION:
            got[h] = cached
        else:
            tasks.append((h, env, data_dir))
    bar = tqdm(total=len(tasks) + len(got), initial=len(got), desc=f"exact ceiling {track}", unit="house",
               disable=not progress)
    for task, res in run_tasks(house_exact, tasks, *runner):
        got[task[0]] = res
        write_text(paths[task[0]], json.dumps(res) + "\n")
        bar.update()
    bar.close()
    return got


def exact_summary(houses: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """A track's ceilings (:func:`ceiling_record`) in a few numbers: houses proven and left
    bounded, the reachable share's minimum and mean, the union-versus-replay excess (the exact
    searches' and the random walks'), and per batch the reachable share and the houses whose
    fewest steps the exact search found below the beam search's."""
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
        by_batch.setdefault(stratum(r["house"])[0], []).append(r)
    out["by_batch"] = {str(b): _batch_summary(rs) for b, rs in sorted(by_batch.items())}
    return out


def _batch_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    share = [r["reachable_share"] for r in rows]
    d = {"houses": len(rows), "goal": rows[0]["goal"], "reachable_share_min": min(share),
         "reachable_share_mean": float(np.mean(share)),
         # a goal of 1 is never passed by design (the gennbv track runs to its horizon): not counted
         "goal_out_of_reach": sum(r["goal"] < 1.0 and x <= r["goal"] for x, r in zip(share, rows, strict=True)),
         "fewer_than_the_beam": [r["house"] for r in rows if r["fewest"] is not None
                                 and r.get("beam_fewest") is not None and r["fewest"] < r["beam_fewest"]]}
    return d


def load_ceilings(track: str, path: str | Path | None = None, beam: int = CEILING_BEAM) -> dict[str, dict]:
    """The ceilings of ``track`` by house (default: the file the package ships); a CeilingError
    for a missing file or one made for another dataset, protocol, beam or exact search version."""
    p = Path(path) if path else (operator_ceilings_path(track) if track in OPERATOR_TRACKS
                                 else CEILING_DIR / f"{track}.json")
    hint = f" --out {p.parent}" if track in OPERATOR_TRACKS else ""
    return _read_ceilings(p, _key(track, beam), f"ceilings for the {track} track",
                          f"benchmark ceiling --track {track}{hint}", f"benchmark ceiling --track {track}")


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


def ceiling_status(track: str, path: str | Path | None = None) -> str:
    """One line on how sure ``track``'s ceilings are: the houses whose fewest steps are proven,
    those left between proven bounds, the reachable share; or why there are none here."""
    try:
        houses = load_ceilings(track, path)
    except (CeilingError, ValueError) as exc:   # ValueError: an operator's track without the operator's seed
        return f"Ceilings not available here: {exc}"
    rows = list(houses.values())
    reach = min(r["reachable_share"] for r in rows)
    searched = [r for r in rows if r["goal"] < 1.0]
    # the outside track's are shapes and meshes, not houses
    unit = "targets" if track == "outside" else "houses"
    each = "target" if track == "outside" else "house"
    if not searched:
        return (f"Ceilings of {len(rows)} {unit}: the goal is never reached by design, so the AUC@30 ceiling is the "
                f"beam search's best running area; at least {100 * reach:.2f}% of each {each}'s surface is reachable.")
    proven = [r for r in searched if r["fewest_proven"]]
    bounded = [r for r in searched if not r["fewest_proven"] and r["fewest"] is not None]
    text = (f"Ceilings of {len(rows)} {unit}: the fewest steps proven by the exact search on {len(proven)} of "
            f"{len(searched)}")
    if bounded:
        text += (f"; {len(bounded)} left between proven bounds ({min(r['fewest_lower'] for r in bounded)}-"
                 f"{max(r['fewest'] for r in bounded)} steps), scored against their best sequence found")
    unreached = len(searched) - len(proven) - len(bounded)
    if unreached:
        text += f"; {unreached} with no sequence reaching the goal"
    return text + f"; at least {100 * reach:.2f}% of each {each}'s surface is reachable."
