"""Policies to compare Scan-RL with: circular flight plans (Circ 1/2/3 and the 27-step
multi-house path), a random policy, a greedy oracle that looks one step ahead with the ground
truth, and a hand-engineered information-gain planner.

Plans are written as discrete actions (0 +az, 1 -az, 2 +el, 3 -el, 4 +dist, 5 -dist). In the
continuous space each becomes the largest action in range along that axis.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from scanrl.env import ScanEnv
from scanrl.poses import Pose, continuous_step, discrete_step
from scanrl.recon.occupancy import OccupancyGrid

CIRCULAR = ("circ1", "circ2", "circ3", "circ27")
BASELINES = CIRCULAR + ("random", "oracle", "infogain")


def _levels(env: ScanEnv) -> tuple[int, int, int]:
    """(elevation levels, index of the start elevation, distance moves from start to nearest)."""
    cfg = env.cfg
    if cfg.action_space == "discrete":
        els = np.asarray(cfg.elevation_levels_deg)
        start_el = int(np.argmin(np.abs(els - cfg.start_elevation_deg)))
        dists = np.asarray(cfg.distance_levels)
        n_in = int(np.argmin(np.abs(dists - cfg.start_pose_distance())) - np.argmin(dists))
        return len(els), start_el, n_in
    lo, hi = cfg.elevation_range_deg
    step = cfg.continuous_range[1]
    start = cfg.start_elevation_deg
    levels = [start - k * step for k in range(1, 10) if start - k * step >= lo - 1e-9][::-1] + [start] + \
             [start + k * step for k in range(1, 10) if start + k * step <= hi + 1e-9]
    n_in = int(np.ceil((cfg.start_pose_distance() - cfg.min_distance) / cfg.continuous_range[2] - 1e-9))
    return len(levels), levels.index(start), n_in


def circular_plan(name: str, env: ScanEnv) -> list[int]:
    """The discrete action sequence of a circular baseline for ``env``'s setup.

    Circ 1: up to the top ring, move in to the nearest distance, circle, then the rings below.
    Circ 2: move straight in, circle, then the bottom ring, then the top ring.
    Circ 3: like Circ 1 but starting with the bottom ring.
    circ27: Circ 1 run for exactly 27 steps (2 distance reductions and every view of the 3
    rings at the nearest distance, closing the last ring), as in the multi-house experiment.
    """
    n_el, mid, n_in = _levels(env)
    az_step = env.cfg.azimuth_step_deg if env.cfg.action_space == "discrete" else env.cfg.continuous_range[0]
    ring = [0] * (int(round(360.0 / az_step)) - 1)
    top, bottom = n_el - 1, 0
    if name in ("circ1", "circ27"):
        plan = [2] * (top - mid) + [5] * n_in
        for lvl in range(top, -1, -1):
            plan += ring + ([3] if lvl > 0 else [])
        if name == "circ27":
            plan = (plan + [0] * 27)[:27]
    elif name == "circ2":
        plan = [5] * n_in + ring + [3] * (mid - bottom) + ring
        levels_above = list(range(mid + 1, n_el))
        if levels_above:
            plan += [2] * (levels_above[0] - bottom)
            for i in range(len(levels_above)):
                plan += ring + ([2] if i < len(levels_above) - 1 else [])
    elif name == "circ3":
        plan = [3] * (mid - bottom) + [5] * n_in
        for lvl in range(bottom, n_el):
            plan += ring + ([2] if lvl < top else [])
    else:
        raise ValueError(f"unknown circular baseline {name!r} (known: {', '.join(CIRCULAR)})")
    return plan


def to_env_action(env: ScanEnv, a: int):
    """A discrete action index as ``env``'s action (the largest move in the continuous space)."""
    if env.cfg.action_space == "discrete":
        return a
    daz, del_, dd = env.cfg.continuous_range
    vec = {0: (daz, 0, 0), 1: (-daz, 0, 0), 2: (0, del_, 0), 3: (0, -del_, 0), 4: (0, 0, dd), 5: (0, 0, -dd)}[a]
    return np.asarray(vec, dtype=np.float32)


def _next_pose(env: ScanEnv, a: int) -> Pose:
    cfg = env.cfg
    if cfg.action_space == "discrete":
        return discrete_step(env.pose, a, cfg.azimuth_step_deg, cfg.elevation_levels_deg, cfg.distance_levels)
    return continuous_step(env.pose, to_env_action(env, a), cfg.continuous_range, cfg.elevation_range_deg,
                           (cfg.min_distance, cfg.max_distance))


def oracle_action(env: ScanEnv) -> int:
    """Greedy one-step look-ahead with the ground truth: the action whose next view gives the
    largest reward (coverage gain minus movement)."""
    cfg = env.cfg
    best, best_r = 0, -np.inf
    here = env.pose
    c = env.depth_camera
    for a in range(6):
        nxt = _next_pose(env, a)
        if nxt == here:
            continue
        depth, m = env.fusable_depth(nxt)
        env.grid.integrate(depth, m, c.fx, c.fy, c.cx, c.cy)
        cov = env.grid.tracked_coverage
        env.grid.undo()
        r = cfg.k_c * 100 * (cov - env.coverage) - cfg.k_x * float(np.linalg.norm(nxt.position() - here.position()))
        if r > best_r:
            best, best_r = a, r
    return best


@dataclass
class InfoGainPlanner:
    """Next-best view by volumetric information gain: after each view the depth rays update
    a log-odds occupancy grid; each reachable next pose is scored by the unobserved-voxel gain of
    its view minus ``travel_cost`` gain units per unit moved; the best one wins."""

    travel_cost: float = 2.0
    voxel: float = 2.0
    grid: object = field(default=None, repr=False)

    def reset(self, env: ScanEnv) -> None:
        cfg = env.cfg.tsdf
        self.grid = OccupancyGrid(cfg.lo, cfg.hi, self.voxel, cfg.max_depth)
        self.observe(env)

    def observe(self, env: ScanEnv) -> None:
        c = env.depth_camera
        depth, m = env.fusable_depth()
        self.grid.update(depth, m, c.fx, c.fy, c.cx, c.cy)

    def action(self, env: ScanEnv) -> int:
        here = env.pose
        scores = []
        for a in range(6):
            nxt = _next_pose(env, a)
            if nxt == here:
                scores.append(-np.inf)
                continue
            gain = self.grid.unobserved_gain(env.camera_pose(nxt), env.depth_camera, bound=env.cfg.scene_radius)
            scores.append(gain - self.travel_cost * float(np.linalg.norm(nxt.position() - here.position())))
        return int(np.argmax(scores))


@dataclass
class EpisodeResult:
    """One scanning episode: steps taken, distance covered (units), coverage per step (fraction,
    index 0 = after the first view), whether the terminal coverage was reached, and the path."""

    policy: str
    house: str
    steps: int
    distance: float
    coverage: list[float]
    solved: bool
    path: list[tuple[float, float, float]]
    rewards: list[float]

    @property
    def final_coverage(self) -> float:
        return self.coverage[-1]

    @classmethod
    def of(cls, env: ScanEnv, policy: str, distance: float, rewards: list[float], solved: bool) -> EpisodeResult:
        """The episode ``env`` has just run: a step per reward, its coverage curve and path."""
        return cls(policy=policy, house=env.target.name, steps=len(rewards), distance=distance,
                   coverage=list(env.coverage_curve), solved=solved,
                   path=[tuple(p.as_array().tolist()) for p in env.path], rewards=rewards)


def run_episode(env: ScanEnv, policy: str | Callable[[ScanEnv, np.ndarray], object], max_steps: int | None = None,
                seed: int | None = 0, house: str | None = None) -> EpisodeResult:
    """Run ``policy`` (a baseline name, or a callable (env, obs) -> action) for one episode."""
    obs, info = env.reset(seed=seed, options={"house": house} if house else None)
    limit = max_steps if max_steps is not None else env.cfg.max_steps
    name = policy if isinstance(policy, str) else getattr(policy, "__name__", "policy")
    plan: list[int] | None = None
    planner = None
    rng = np.random.Generator(np.random.PCG64(0 if seed is None else seed))
    if isinstance(policy, str):
        if policy in CIRCULAR:
            plan = circular_plan(policy, env)
            limit = min(limit, len(plan))
        elif policy == "infogain":
            planner = InfoGainPlanner()
            planner.reset(env)
        elif policy not in ("random", "oracle"):
            raise ValueError(f"unknown baseline {policy!r} (known: {', '.join(BASELINES)})")
    distance, rewards = 0.0, []
    terminated = truncated = False
    steps = 0
    while steps < limit and not (terminated or truncated):
        if plan is not None:
            action = to_env_action(env, plan[steps])
        elif policy == "random":
            action = to_env_action(env, int(rng.integers(6)))
        elif policy == "oracle":
            action = to_env_action(env, oracle_action(env))
        elif planner is not None:
            action = to_env_action(env, planner.action(env))
        else:
            action = policy(env, obs)
        obs, r, terminated, truncated, info = env.step(action)
        if planner is not None:
            planner.observe(env)
        distance += info["distance_moved"]
        rewards.append(r)
        steps += 1
    return EpisodeResult.of(env, name, distance, rewards, bool(terminated))
