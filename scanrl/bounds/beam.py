"""How few steps any discrete policy needs, found by a beam search over action sequences.

Each pose's view is fused alone once, giving the set of ground-truth points it observes
(:func:`scanrl.bounds.views.view_masks`); a sequence's coverage is estimated as the union of its
views' sets (fusing several views can also join or erase surface voxels, so this is an
estimate), and the best ``beam`` sequences of each length are kept. The first length whose best
union reaches the goal is replayed in the env for its true coverage. On BAT6_SETA_HOUSE44 this
shows Circ 3's step counts are the fewest found in all four discrete setups; the exact search of
:mod:`scanrl.bounds.exact` proves or bounds them.
"""
from __future__ import annotations

from dataclasses import dataclass

from scanrl.bounds.views import ViewMasks, pose_key, view_masks
from scanrl.limits import CURVE_STEPS
from scanrl.poses import Pose, discrete_step


@dataclass
class StepBound:
    """``steps``: the fewest steps found to reach ``goal`` (None if not within ``max_steps``);
    ``actions`` that do it; ``union_coverage`` their estimate, ``replayed_coverage`` the env's;
    ``best_short`` the best union coverage one step shorter."""

    steps: int | None
    actions: list[int]
    union_coverage: float
    replayed_coverage: float
    best_short: float


def replay(env, actions: list[int]) -> float:
    """The env's coverage after ``actions`` from the start pose (the env is left reset)."""
    env.reset(seed=0)
    for a in actions:
        env.step(a)
    replayed = env.coverage
    env.reset(seed=0)
    return replayed


def fewest_steps(env, goal: float | None = None, max_steps: int | None = None, beam: int = 3000,
                 best_if_unreached: bool = False, seen: ViewMasks | None = None) -> StepBound:
    """Beam search from ``env``'s start pose (discrete action space only). If no sequence of at
    most ``max_steps`` (default: the env's own limit) reaches ``goal``, ``steps`` is None and, with
    ``best_if_unreached``, the ``actions`` are the best sequence of ``max_steps`` found (replayed
    like a reaching one). ``seen``: the env's views already fused (a caller that has them)."""
    cfg = env.cfg
    max_steps = cfg.max_steps if max_steps is None else max_steps
    if cfg.action_space != "discrete":
        raise ValueError("fewest_steps needs the discrete action space")
    goal = cfg.terminal_coverage if goal is None else goal
    env.reset(seed=0)
    seen = seen or view_masks(env)

    start = Pose(cfg.start_azimuth_deg, cfg.start_elevation_deg, cfg.start_pose_distance())
    frontier = [(start, seen(start).copy(), [])]
    prev_best = float(frontier[0][1].mean())
    for k in range(1, max_steps + 1):
        nxt: dict[tuple, tuple] = {}
        for pose, mask, acts in frontier:
            for a in range(6):
                p2 = discrete_step(pose, a, cfg.azimuth_step_deg, cfg.elevation_levels_deg, cfg.distance_levels)
                m2 = mask | seen(p2)
                key = (pose_key(p2), m2.tobytes())
                nxt.setdefault(key, (p2, m2, acts + [a]))
        frontier = sorted(nxt.values(), key=lambda t: -t[1].mean())[:beam]
        best = float(frontier[0][1].mean())
        if best > goal:
            actions = frontier[0][2]
            return StepBound(k, actions, best, replay(env, actions), prev_best)
        prev_best = best
    if best_if_unreached and frontier[0][2]:
        actions = frontier[0][2]
        return StepBound(None, actions, prev_best, replay(env, actions), prev_best)
    env.reset(seed=0)
    return StepBound(None, [], prev_best, float("nan"), prev_best)


def best_running_area(env, steps: int = CURVE_STEPS, beam: int = 3000) -> list[int]:
    """The action sequence of ``steps`` whose running coverage has the largest area (the best
    AUC over ``steps``), by the same beam search as :func:`fewest_steps` with the sum of the
    union coverages so far as its score; the caller replays it for the true curve."""
    cfg = env.cfg
    if cfg.action_space != "discrete":
        raise ValueError("best_running_area needs the discrete action space")
    env.reset(seed=0)
    seen = view_masks(env)

    start = Pose(cfg.start_azimuth_deg, cfg.start_elevation_deg, cfg.start_pose_distance())
    frontier = [(start, seen(start).copy(), [], 0.0)]
    for _ in range(steps):
        nxt: dict[tuple, tuple] = {}
        for pose, mask, acts, area in frontier:
            for a in range(6):
                p2 = discrete_step(pose, a, cfg.azimuth_step_deg, cfg.elevation_levels_deg, cfg.distance_levels)
                m2 = mask | seen(p2)
                key = (pose_key(p2), m2.tobytes())
                cand = (p2, m2, acts + [a], area + float(m2.mean()))
                if key not in nxt or cand[3] > nxt[key][3]:
                    nxt[key] = cand
        frontier = sorted(nxt.values(), key=lambda t: -t[3])[:beam]
    env.reset(seed=0)
    return frontier[0][2]
