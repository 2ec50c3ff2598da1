"""Views of a mesh one has: chosen from a dense candidate set by coverage, then ordered into a
short flight (the offline planners of aerial scanning, as in Roberts et al. 2017 and Hepp et al.
2018, on the env's orbit).

Candidates: the orbit poses at half the env's azimuth step, at ``ELEVATIONS`` levels spread over
the env's elevation range, and at each of its distance levels (240 by default, against the discrete
env's 72), each aimed at the middle of the target's height (the env's poses aim at the ground under
its centre, which leaves a tall target's top at the image's edge). Each candidate's view is fused
alone once (:class:`scanrl.bounds.views.ViewMasks`), giving the points it covers.

1. **Choose.** From the start pose, add the candidate that covers the most points not yet covered
   (greedy, the classic (1 - 1/e) rule for a submodular objective) until the union passes the goal.
2. **Overlap.** With an overlap of k, views are added (greedy on the points not yet k-seen) until
   the wanted share of points is k-seen: covered by at least k views, two of which see it at least
   :data:`MIN_TRIANGULATION_DEG` apart (the angle at the point between their rays; structure from
   motion cannot place a point whose rays are near parallel). Throughout, one view a ray from the
   centre, so that no view is a zoom of another.
3. **Check.** The chosen views are fused together, as the env does; while the fusion falls short,
   the candidate covering most of what it misses is added.
4. **Prune.** A view whose removal keeps the fused coverage above the goal (and the overlap) is
   dropped (the start stays), the least useful first.
5. **Order.** The views are visited from the start pose by the shortest open tour found
   (nearest neighbour, then 2-opt on the camera positions' distances).

Any other planner's path (a policy's, a baseline's) is topped up the same way (:func:`top_up`): the
path's views count as chosen, candidates are added by steps 1-3, and the added views are flown as a
tour from the path's last pose.
"""
from __future__ import annotations

import numpy as np

from scanrl.bounds.views import ViewMasks
from scanrl.poses import Pose

#: Elevation levels of the candidate set, spread evenly over the env's elevation levels' range.
ELEVATIONS = 5
#: The least angle (degrees) at a point between two of the rays that see it for the point to count
#: as seen in overlap: photogrammetry's minimum triangulation angle.
MIN_TRIANGULATION_DEG = 5.0


def candidate_poses(cfg, aim_height: float = 0.0) -> list[Pose]:
    """The dense candidate set of the module doc, aimed at (0, 0, ``aim_height``) (scene units)."""
    step = cfg.azimuth_step_deg / 2.0
    n_az = int(round(360.0 / step))
    lo, hi = min(cfg.elevation_levels_deg), max(cfg.elevation_levels_deg)
    els = np.unique(np.concatenate([np.linspace(lo, hi, ELEVATIONS), cfg.elevation_levels_deg]))
    return [Pose(float(np.mod(cfg.start_azimuth_deg + i * step, 360.0)), float(el), float(d), float(aim_height))
            for i in range(n_az) for el in els for d in cfg.distance_levels]


def k_seen(masks: np.ndarray, k: int, cameras: np.ndarray, points: np.ndarray,
           min_angle_deg: float = MIN_TRIANGULATION_DEG) -> np.ndarray:
    """(P,) bool: the points at least ``k`` of the (n_views, P) bool ``masks`` cover, two of those
    views seeing the point at least ``min_angle_deg`` apart. ``cameras`` (n_views, 3) the views'
    positions, ``points`` (P, 3) the points, in one frame."""
    masks = np.asarray(masks, dtype=bool)
    enough = masks.sum(axis=0) >= k
    if k < 2 or not enough.any():
        return enough
    rays = np.asarray(cameras, dtype=np.float64)[:, None, :] - np.asarray(points, dtype=np.float64)[None, :, :]
    rays /= np.maximum(np.linalg.norm(rays, axis=-1, keepdims=True), 1e-12)
    cos_max = np.cos(np.radians(min_angle_deg))
    apart = np.zeros(masks.shape[1], dtype=bool)
    for a in range(len(masks)):
        for b in range(a + 1, len(masks)):
            both = masks[a] & masks[b] & ~apart
            apart[both] = np.einsum("pi,pi->p", rays[a, both], rays[b, both]) <= cos_max
    return enough & apart


def overlap_share(masks: np.ndarray, k: int, cameras: np.ndarray, points: np.ndarray) -> float:
    """The share of ``points`` that are :func:`k_seen` by the views of ``masks`` at ``cameras``."""
    return float(k_seen(masks, k, cameras, points).mean()) if len(masks) else 0.0


class _Selection:
    """The candidates, their masks and rays, and the views chosen so far (the start first)."""

    def __init__(self, env, cands: list[Pose], chosen: int = 1):
        self.cands = cands
        self.seen = ViewMasks(env)
        self.masks = np.stack([self.seen(p) for p in cands])
        self.positions = np.stack([p.position() for p in cands])
        self.points = env.target.gt_points
        # views on one ray from the centre (the same azimuth and elevation) see the same sides: a
        # second one is a zoom that adds no baseline, so one a ray
        self.ray = np.unique(np.round([[p.azimuth_deg, p.elevation_deg] for p in cands], 6), axis=0,
                             return_inverse=True)[1].reshape(-1)
        self.chosen = list(range(chosen))

    def free(self) -> np.ndarray:
        """(n,) bool: candidates on a ray no chosen view is on."""
        return ~np.isin(self.ray, self.ray[self.chosen])

    def add_best(self, wanted: np.ndarray) -> bool:
        """Add the free candidate covering most ``wanted`` (P,) points; False if none adds any."""
        gain = np.where(self.free(), (self.masks & wanted).sum(axis=1), -1)
        best = int(np.argmax(gain))
        if gain[best] <= 0:
            return False
        self.chosen.append(best)
        return True

    def fused(self, chosen: list[int] | None = None) -> float:
        return self.seen.fused_coverage([self.cands[i] for i in (self.chosen if chosen is None else chosen)])

    def k_seen(self, k: int, chosen: list[int] | None = None) -> np.ndarray:
        views = self.chosen if chosen is None else chosen
        return k_seen(self.masks[views], k, self.positions[views], self.points)

    def overlap(self, k: int, chosen: list[int] | None = None) -> float:
        return float(self.k_seen(k, chosen).mean())


def densify(views: list[Pose], max_angle_deg: float) -> list[Pose]:
    """``views`` with orbit poses inserted between consecutive ones that the centre sees more than
    ``max_angle_deg`` apart (directions interpolated on the sphere, distances linearly): structure
    from motion matches neighbouring images, and SIFT's matches thin out past a few tens of
    degrees. 0 leaves them as they are."""
    if max_angle_deg <= 0 or len(views) < 2:
        return list(views)
    out = [views[0]]
    for a, b in zip(views[:-1], views[1:], strict=True):
        ua, ub = a.position() / a.distance, b.position() / b.distance
        angle = float(np.degrees(np.arccos(np.clip(ua @ ub, -1.0, 1.0))))
        n = int(np.ceil(angle / max_angle_deg)) - 1
        w = np.radians(angle)
        for k in range(1, n + 1):
            t = k / (n + 1)
            if np.sin(w) > 1e-6:
                u = (np.sin((1 - t) * w) * ua + np.sin(t * w) * ub) / np.sin(w)
                az = float(np.degrees(np.arctan2(u[0], u[1])) % 360.0)
                el = float(np.degrees(np.arcsin(np.clip(u[2], -1.0, 1.0))))
            else:   # opposite directions: no great circle is the one; go round in azimuth
                az = float((a.azimuth_deg + t * 180.0) % 360.0)
                el = float((1 - t) * a.elevation_deg + t * b.elevation_deg)
            out.append(Pose(az, el, float((1 - t) * a.distance + t * b.distance),
                            float((1 - t) * a.aim_height + t * b.aim_height)))
        out.append(b)
    return out


def select_views(env, goal: float, max_views: int, overlap: int = 1, overlap_goal: float = 0.9) -> list[Pose]:
    """The views of ``env``'s target (reset or not) chosen, checked, pruned and ordered as the
    module doc says, the start pose first; at most ``max_views`` (fewer where the goals are met
    sooner). With ``overlap`` k > 1, views are also added until ``overlap_goal`` of the points are
    covered by at least k views on k different rays from the centre (structure from motion needs
    each point in several images, from directions apart). The env is left reset."""
    env.reset(seed=0)
    start = env.pose
    sel = _Selection(env, [start] + [p for p in candidate_poses(env.cfg, env.target.middle_height) if p != start])
    fused = _fill(sel, env, goal, max_views, overlap, overlap_goal)
    if fused > goal:
        need = min(overlap_goal, sel.overlap(overlap)) if overlap > 1 else 0.0
        sel.chosen = _prune(sel, goal, overlap, need)
    order = _tour([sel.cands[i].position() for i in sel.chosen])
    env.reset(seed=0)
    return [sel.cands[sel.chosen[i]] for i in order]


def _fill(sel: _Selection, env, goal: float, max_views: int, overlap: int, overlap_goal: float) -> float:
    """Steps 1-3 of the module doc on ``sel`` (its chosen views kept): candidates added until
    the union covers ``goal``, then until ``overlap_goal`` is ``overlap``-seen, then while the
    views fused together fall short of ``goal``; at most ``max_views`` chosen. Returns the fused
    coverage."""
    while sel.masks[sel.chosen].any(axis=0).mean() <= goal and len(sel.chosen) < max_views:
        if not sel.add_best(~sel.masks[sel.chosen].any(axis=0)):
            break
    while overlap > 1 and len(sel.chosen) < max_views:
        seen_k = sel.k_seen(overlap)
        if seen_k.mean() >= overlap_goal or not sel.add_best(~seen_k):
            break
    fused = sel.fused()
    while fused <= goal and len(sel.chosen) < max_views:
        if not sel.add_best(~env.grid.covered_points()):      # the grid holds the last fusion
            break
        fused = sel.fused()
    return fused


def top_up(env, path: list[Pose], goal: float, overlap: int, overlap_goal: float, max_views: int) -> list[Pose]:
    """Views to fly after ``path`` (the poses a planner visited, the start first) so that the plan
    meets the default planner's goals: ``goal`` of the points covered and ``overlap_goal`` of them
    seen by ``overlap`` views (:func:`k_seen`), candidates of the dense set added as steps 1-3 of
    the module doc add them (one a ray from the centre), up to ``max_views`` distinct views in all,
    and ordered as a tour from the path's last pose. Empty where the path meets the goals already
    or ``overlap`` is 1 (a path for coverage alone is left as flown). The env is left reset."""
    env.reset(seed=0)
    flown = list(dict.fromkeys(path))
    if overlap < 2 or not flown:
        return []
    known = set(flown)
    cands = flown + [p for p in candidate_poses(env.cfg, env.target.middle_height) if p not in known]
    sel = _Selection(env, cands, chosen=len(flown))
    _fill(sel, env, goal, max_views, overlap, overlap_goal)
    added = sel.chosen[len(flown):]
    env.reset(seed=0)
    if not added:
        return []
    order = _tour([path[-1].position()] + [cands[i].position() for i in added])
    return [cands[added[i - 1]] for i in order[1:]]


def _prune(sel: _Selection, goal: float, overlap: int, need: float) -> list[int]:
    """The chosen views less every one (the start's kept) whose removal keeps the fused coverage
    above ``goal`` and the ``overlap``-view share at ``need``, the latest chosen (the least useful
    by the greedy rule) tried first."""
    keep = list(sel.chosen)
    for i in reversed(sel.chosen[1:]):
        trial = [j for j in keep if j != i]
        if sel.fused(trial) > goal and (overlap <= 1 or sel.overlap(overlap, trial) >= need):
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
