"""Views of a mesh one has: chosen from a dense candidate set by coverage, then ordered into a
short flight (the offline planners of aerial scanning, as in Roberts et al. 2017 and Hepp et al.
2018, on the env's orbit).

Candidates: the orbit poses at half the env's azimuth step, at ``ELEVATIONS`` levels spread over
the env's elevation range, and at each of its distance levels (240 by default, against the discrete
env's 72). Each candidate's view is fused alone once (:class:`scanrl.bounds.views.ViewMasks`),
giving the points it covers.

1. **Choose.** From the start pose, add the candidate that covers the most points not yet covered
   (greedy, the classic (1 - 1/e) rule for a submodular objective) until the union passes the goal.
2. **Check.** The chosen views are fused together, as the env does; while the fusion falls short,
   the candidate covering most of what it misses is added.
3. **Prune.** A view whose removal keeps the fused coverage above the goal is dropped (the start
   stays), the least useful first.
4. **Order.** The views are visited from the start pose by the shortest open tour found
   (nearest neighbour, then 2-opt on the camera positions' distances).
"""
from __future__ import annotations

import numpy as np

from scanrl.bounds.views import ViewMasks
from scanrl.poses import Pose

#: Elevation levels of the candidate set, spread evenly over the env's elevation levels' range.
ELEVATIONS = 5


def candidate_poses(cfg) -> list[Pose]:
    """The dense candidate set of the module doc."""
    step = cfg.azimuth_step_deg / 2.0
    n_az = int(round(360.0 / step))
    lo, hi = min(cfg.elevation_levels_deg), max(cfg.elevation_levels_deg)
    els = np.unique(np.concatenate([np.linspace(lo, hi, ELEVATIONS), cfg.elevation_levels_deg]))
    return [Pose(float(np.mod(cfg.start_azimuth_deg + i * step, 360.0)), float(el), float(d))
            for i in range(n_az) for el in els for d in cfg.distance_levels]


def select_views(env, goal: float, max_views: int) -> list[Pose]:
    """The views of ``env``'s target (reset or not) chosen, checked, pruned and ordered as the
    module doc says, the start pose first; at most ``max_views`` (fewer where the goal is passed
    sooner; all ``max_views`` where it cannot be). The env is left reset."""
    cfg = env.cfg
    env.reset(seed=0)
    start = env.pose
    cands = [start] + [p for p in candidate_poses(cfg) if p != start]
    seen = ViewMasks(env)
    masks = np.stack([seen(p) for p in cands])
    chosen = [0]
    covered = masks[0].copy()
    while covered.mean() <= goal and len(chosen) < max_views:
        gain = (masks & ~covered).sum(axis=1)
        gain[chosen] = -1
        best = int(np.argmax(gain))
        if gain[best] <= 0:
            break
        chosen.append(best)
        covered |= masks[best]
    fused = seen.fused_coverage([cands[i] for i in chosen])
    while fused <= goal and len(chosen) < max_views:
        missed = ~env.grid.covered_points()      # the grid holds the last fusion
        gain = (masks & missed).sum(axis=1)
        gain[chosen] = -1
        best = int(np.argmax(gain))
        if gain[best] <= 0:
            break
        chosen.append(best)
        fused = seen.fused_coverage([cands[i] for i in chosen])
    if fused > goal:
        chosen = _prune(seen, cands, chosen, goal)
    order = _tour([cands[i].position() for i in chosen])
    env.reset(seed=0)
    return [cands[chosen[i]] for i in order]


def _prune(seen: ViewMasks, cands: list[Pose], chosen: list[int], goal: float) -> list[int]:
    """``chosen`` less every view (the start's kept) whose removal keeps the fused coverage above
    ``goal``, the latest chosen (the least useful by the greedy rule) tried first."""
    keep = list(chosen)
    for i in reversed(chosen[1:]):
        trial = [j for j in keep if j != i]
        if seen.fused_coverage([cands[j] for j in trial]) > goal:
            keep = trial
    return keep


def _tour(points: list[np.ndarray]) -> list[int]:
    """An open tour from point 0 through all ``points`` (indices): nearest neighbour, then 2-opt
    until no reversal shortens it."""
    p = np.asarray(points, dtype=np.float64)
    d = np.linalg.norm(p[:, None] - p[None, :], axis=-1)
    order, left = [0], set(range(1, len(p)))
    while left:
        nxt = min(left, key=lambda j: (d[order[-1], j], j))
        order.append(nxt)
        left.remove(nxt)
    improved = True
    while improved:
        improved = False
        for i in range(1, len(order) - 1):
            for j in range(i + 1, len(order)):
                a, b = order[i - 1], order[i]
                c = order[j]
                e = order[j + 1] if j + 1 < len(order) else None
                before = d[a, b] + (d[c, e] if e is not None else 0.0)
                after = d[a, c] + (d[b, e] if e is not None else 0.0)
                if after < before - 1e-9:
                    order[i:j + 1] = order[i:j + 1][::-1]
                    improved = True
    return order
