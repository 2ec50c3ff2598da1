"""The Scan-RL Gymnasium environment: a camera on an orbit around a house, grayscale image
observations, TSDF fusion of depth and a reward for surface coverage.

Reward (the paper's): if coverage exceeds the terminal coverage, ``terminal_bonus`` and the
episode ends; otherwise ``k_c * dC - k_x * dX - step_penalty``, with dC the coverage gained in
percentage points and dX the camera's Euclidean move in units. ``info`` carries every term.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import replace
from pathlib import Path
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from houses3k.model.ids import DEFAULT_HOUSE
from houses3k.render.camera import Camera
from scanrl.config import EnvConfig
from scanrl.poses import Pose, continuous_step, discrete_step
from scanrl.recon.tsdf import TSDF
from scanrl.sensors import SeenMap, depth_frame, depth_range, gray_frame, has_seen_map, image_kind
from scanrl.target_store import TargetStore
from scanrl.targets import Target, env_target, target_kind

#: The parts of a step's reward, the keys of ``info["reward_terms"]``.
REWARD_TERMS = ("coverage", "movement", "step", "terminal")


class ScanEnv(gym.Env):
    """Next-best-view scanning: a camera on an orbit around one target per episode, seeing grayscale
    images and fusing depth into a TSDF, rewarded for the surface it covers.

    ## Action space
    ``action_space="discrete"`` (the default): ``Discrete(6)``.

    | action | move |
    |---|---|
    | 0 | azimuth + ``azimuth_step_deg`` (wraps at 360) |
    | 1 | azimuth - ``azimuth_step_deg`` |
    | 2 | one elevation level up (``elevation_levels_deg``; stays at the top level) |
    | 3 | one elevation level down (stays at the bottom level) |
    | 4 | one distance level out (``distance_levels``; stays at the farthest) |
    | 5 | one distance level in (stays at the nearest) |

    ``action_space="continuous"``: ``Box(-r, r, (3,), float32)`` with ``r = continuous_range``, the
    move (d_azimuth deg, d_elevation deg, d_distance units); elevation clamps to
    ``elevation_range_deg``, distance to [``min_distance``, ``max_distance``]. An action out of range,
    NaN or of the wrong shape is a ``ValueError`` naming it.

    ## Observation space
    ``Box(0, 255, (frame_stack, image_size, image_size), uint8)``, by default (6, 84, 84): channel 0 the
    current grayscale frame (a 160x120 render, box-filtered to 84x84), channel k the frame k steps
    earlier; at reset every channel holds the first frame. ``sensor`` (:mod:`scanrl.sensors`) changes
    what a frame is: ``depth`` the depth image (no texture needed); with ``+seen`` the last channel
    is the map of the target's surface seen so far, turned to the camera, not an old frame.

    ## Rewards
    ``k_c * dC - k_x * dX - step_penalty`` per step, with dC the coverage gained in percentage points
    and dX the camera's Euclidean move in units (defaults 1, 0.02, 2: the paper's); ``terminal_bonus``
    (100) alone on the step whose coverage exceeds ``terminal_coverage``. Coverage is the share of the
    target's ground-truth points with a TSDF surface voxel within ``coverage_threshold`` units.

    ## Starting state
    Azimuth ``start_azimuth_deg`` (0), elevation ``start_elevation_deg`` (45), the farthest distance;
    an empty TSDF, into which the first view is fused. The target is ``house``, or one of ``houses``
    drawn from the env's RNG (``reset(seed=)``), or ``options={"house": ID}`` for one reset. Each is
    a target id (:func:`scanrl.targets.target_kind`): a Houses3K house, a shape of houses3k.shapes
    (``SHAPE_S0_0007`` plain, ``SHAPE_S0_0007_SETB`` painted with a texture set) or ``stanford_bunny``.

    ## Episode end
    Terminated when coverage exceeds ``terminal_coverage`` (0.96), or the house's batch's entry of
    ``terminal_coverage_by_batch`` (the attribute ``terminal_coverage`` holds the current house's);
    truncated after ``max_steps`` (:data:`scanrl.limits.TRAIN_STEPS`) when built directly. Under
    ``gymnasium.make`` the env never truncates itself (``truncate=False``): the TimeLimit wrapper
    the ids are registered with does, at ``max_episode_steps`` (the same TRAIN_STEPS unless given).

    ## Info
    The same keys after ``reset`` as after ``step``: ``coverage`` (fraction), ``coverage_pct``,
    ``delta_coverage_pct``, ``pose`` (azimuth deg, elevation deg, distance units), ``position`` (3,)
    units, ``distance_moved`` (units), ``step``, ``reward_terms`` (coverage, movement, step, terminal;
    all zero at reset), ``house`` and ``scale`` (scene units per metre); with ``report_reachable``,
    ``coverage_reachable`` (fraction of the reachable points, see :meth:`reachable`).

    ## Arguments
    - ``house``: a house id (``"BAT6_SETA_HOUSE44"``, the default when nothing else is given);
    - ``houses``: house ids, one drawn per episode;
    - ``target``: a :class:`scanrl.targets.Target` to scan instead (the bunny, say);
    - ``data_dir``: read houses from a generated dataset instead of building them in memory;
    - ``config``: an :class:`scanrl.config.EnvConfig`, or its fields as a dict (a policy card's
      ``env``: ``EnvConfig.from_dict``); keyword ``overrides`` replace its fields;
    - ``render_mode``: ``"rgb_array"`` to keep the colour view for ``render()``;
    - ``target_cache``: a dict of built targets shared with other envs (a vector env's);
    - ``render_threads``: threads of a ray-cast view, 0 for all cores (a process shard uses 1);
    - ``truncate``: end episodes at ``max_steps`` (False: never; a TimeLimit wrapper does, as
      under ``gymnasium.make``);
    - ``report_reachable``: ``info`` also carries ``coverage_reachable``, the share of the target's
      reachable points covered (:mod:`scanrl.visibility`; its ray casts cost about a second per
      target, once);
    - ``target_store``: a directory of built houses (:class:`scanrl.target_store.TargetStore`):
      a house not in memory is read from there, or built and stored, so a reset on a house seen
      by any earlier process is a file read. The default, ``"auto"``, is the store training uses
      (``$SCANRL_CACHE/targets``, else ``~/.cache/scanrl/targets``); ``None`` builds every house
      in memory and writes nothing.

    Vector envs step an env through its public parts: :meth:`move`, then :meth:`view` (or a
    batched render and :meth:`frame_from`), then :meth:`score`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, house: str | None = None, houses: Sequence[str] | None = None,
                 target: Target | None = None, data_dir: str | None = None,
                 config: EnvConfig | dict | None = None, render_mode: str | None = None,
                 target_cache: OrderedDict | None = None, render_threads: int = 0,
                 target_store: str | Path | None = "auto", truncate: bool = True, report_reachable: bool = False,
                 **overrides: Any):
        super().__init__()
        if isinstance(config, dict):   # a TOML [env] table or a policy card's env
            config = EnvConfig.from_dict(config, "ScanEnv config")
        cfg = replace(config or EnvConfig(), **overrides)
        cfg.validate()
        self.cfg = cfg
        self.truncate = bool(truncate)
        self.report_reachable = bool(report_reachable)
        self._reachable: OrderedDict[str, np.ndarray] = OrderedDict()
        if target is None and house is None and not houses:
            house = DEFAULT_HOUSE
        self._fixed_target = target
        self._house_ids = list(houses) if houses else ([house] if house else [])
        for h in self._house_ids:
            target_kind(h)   # an unknown id fails here, with the expected forms
        self._data_dir = data_dir
        self._store = None if not target_store else TargetStore(None if target_store == "auto" else target_store)
        # shared by the envs of a vector env, so envs scanning one house render it in one call
        self._targets: OrderedDict[str, Target] = OrderedDict() if target_cache is None else target_cache
        self.render_mode = render_mode
        self.render_threads = render_threads
        s = cfg.image_size
        self.observation_space = spaces.Box(0, 255, shape=(cfg.frame_stack, s, s), dtype=np.uint8)
        if cfg.action_space == "discrete":
            self.action_space = spaces.Discrete(6)
        else:
            lim = np.asarray(cfg.continuous_range, dtype=np.float32)
            self.action_space = spaces.Box(-lim, lim, dtype=np.float32)
        self.depth_camera = cfg.depth_camera()
        #: what the observation is rendered with: the depth camera unless :meth:`use_camera` set another
        self.image_camera = self.depth_camera
        self.grid = TSDF(cfg.tsdf)
        self.target: Target | None = None
        self.terminal_coverage = cfg.terminal_coverage   # the current house's (EnvConfig.terminal_for)
        self._tracking: Target | None = None
        # the observation: the last frame_stack grayscale views, newest first (with a +seen
        # sensor, the seen map last: scanrl.sensors)
        self._obs_stack = np.zeros((cfg.frame_stack, s, s), dtype=np.uint8)
        self._depth_frames = depth_range(cfg) if image_kind(cfg.sensor) == "depth" else None
        self._seen_maps: OrderedDict[str, SeenMap] | None = OrderedDict() if has_seen_map(cfg.sensor) else None
        self._last_rgb: np.ndarray | None = None
        self.pose = Pose(cfg.start_azimuth_deg, cfg.start_elevation_deg, cfg.start_pose_distance())
        self.coverage = 0.0
        self.steps = 0
        self.path: list[Pose] = []
        self.coverage_curve: list[float] = []
        # with keep_frames: every fused view's (depth (H, W) units, camera-to-world (4, 4)), for
        # an offline reconstruction; not the observation
        self.frames: list[tuple[np.ndarray, np.ndarray]] = []

    # ------------------------------------------------------------------------------------
    def _get_target(self, name: str) -> Target:
        t = self._targets.get(name)
        if t is None:
            t = (self._store.get(name, self.cfg, self._data_dir) if self._store is not None
                 else env_target(name, self.cfg, self._data_dir))
            self._targets[name] = t
            while len(self._targets) > 8:   # bounded memory when a split has hundreds of houses
                self._targets.popitem(last=False)
        return t

    def camera_pose(self, pose: Pose | None = None) -> np.ndarray:
        """(4, 4) camera-to-world matrix of ``pose`` (default: the current pose)."""
        return (pose or self.pose).camera_to_world()

    def use_camera(self, camera: Camera) -> None:
        """Fuse, score and see the reachable surface with ``camera`` (a user's drone camera) instead of
        the config's depth camera; the observation is still rendered by the config's camera
        (:attr:`image_camera`), so a policy sees what it was trained on."""
        if camera != self.depth_camera:
            self.depth_camera = camera
            self._reachable.clear()

    def view(self) -> tuple[np.ndarray, np.ndarray]:
        """Render the current view: (grayscale image, depth of the target only)."""
        assert self.target is not None
        m = self.camera_pose()
        scene = self.target.scene
        out = scene.render(m, self.depth_camera, outputs=self.render_outputs, nthreads=self.render_threads,
                           engine=self.cfg.renderer)
        if self.image_camera is not self.depth_camera:   # the observation from the camera trained with
            seen = scene.render(m, self.image_camera, outputs=tuple(o for o in self.render_outputs if o != "depth"),
                                nthreads=self.render_threads, engine=self.cfg.renderer)
            out = {**out, "gray": seen["gray"], **({"rgb": seen["rgb"]} if "rgb" in seen else {})}
        return self.frame_from(out, 0)

    def fusable_depth(self, pose: Pose | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(depth of the target only, camera-to-world matrix) seen from ``pose`` (default: the
        current one), without the observation image: what look-ahead planners fuse."""
        m = self.camera_pose(pose)
        dep = self.target.scene.render(m, self.depth_camera, outputs=("depth", "mask"), nthreads=self.render_threads,
                                       engine=self.cfg.renderer)
        return np.where(dep["mask"][0], dep["depth"][0], np.inf), m

    def _fuse(self, depth: np.ndarray) -> float:
        c = self.depth_camera
        m = self.camera_pose()
        if self.cfg.keep_frames:
            self.frames.append((depth, m))
        self.grid.integrate(depth, m, c.fx, c.fy, c.cx, c.cy)
        return self.grid.tracked_coverage

    def reachable(self) -> np.ndarray:
        """(P,) bool: the current target's ground-truth points that some pose of the env's pose set
        sees (:func:`scanrl.visibility.reachable_points`), computed once per target."""
        assert self.target is not None
        name = self.target.name
        got = self._reachable.get(name)
        if got is None:
            from scanrl.visibility import reachable_points

            got = self._reachable[name] = reachable_points(self.target, self.cfg, self.depth_camera)
            while len(self._reachable) > 8:
                self._reachable.popitem(last=False)
        return got

    @property
    def coverage_reachable(self) -> float:
        """The share of the target's reachable points covered now, in [0, 1] (``coverage`` is the
        share of all of them)."""
        reach = self.reachable()
        return float(self.grid.covered_points()[reach].sum()) / max(1, int(reach.sum()))

    # ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if self._fixed_target is not None:
            self.target = self._fixed_target
        else:
            name = options.get("house")
            if name is None:
                name = self._house_ids[int(self.np_random.integers(len(self._house_ids)))]
            self.target = self._get_target(name)
        cfg = self.cfg
        self.terminal_coverage = cfg.terminal_for(self.target.name)
        self.pose = Pose(cfg.start_azimuth_deg, cfg.start_elevation_deg, cfg.start_pose_distance())
        self.grid.reset()
        if self._tracking is not self.target:
            self.grid.track(self.target.probe)
            self._tracking = self.target
        self.frames: list[tuple[np.ndarray, np.ndarray]] = []
        gray, depth = self.view()
        self.coverage = self._fuse(depth)
        self._obs_stack[:] = gray
        self._put_seen_map()
        self.steps = 0
        self.path = [self.pose]
        self.coverage_curve = [self.coverage]
        return self._obs_stack.copy(), self._info(dict.fromkeys(REWARD_TERMS, 0.0), moved=0.0)

    def step(self, action):
        moved = self.move(action)
        gray, depth = self.view()
        return self.score(gray, depth, moved)

    def visit(self, pose: Pose):
        """Fly the camera straight to ``pose`` (a planner that jumps between chosen views) and take
        a step there: the same (obs, reward, terminated, truncated, info) as :meth:`step`, the move
        the straight line's length."""
        if self.target is None:
            raise RuntimeError("call reset() before visit()")
        moved = float(np.linalg.norm(pose.position() - self.pose.position()))
        self.pose = pose
        gray, depth = self.view()
        return self.score(gray, depth, moved)

    def move(self, action) -> float:
        """Move the camera by ``action``; returns the distance moved (units)."""
        if self.target is None:
            raise RuntimeError("call reset() before step()")
        cfg = self.cfg
        old = self.pose
        if cfg.action_space == "discrete":
            a = action.item() if isinstance(action, np.ndarray) and action.size == 1 else action
            if isinstance(a, (float, np.floating)):
                if not np.isfinite(a) or a != int(a):
                    raise ValueError(f"discrete action must be an integer 0..5, got {action!r}")
                a = int(a)
            self.pose = discrete_step(old, a, cfg.azimuth_step_deg, cfg.elevation_levels_deg, cfg.distance_levels)
        else:
            self.pose = continuous_step(old, action, cfg.continuous_range, cfg.elevation_range_deg,
                                        (cfg.min_distance, cfg.max_distance))
        return float(np.linalg.norm(self.pose.position() - old.position()))

    def score(self, gray: np.ndarray, depth: np.ndarray, moved: float):
        """Fuse the new view, score it, and return the step's (obs, reward, terminated,
        truncated, info)."""
        cfg = self.cfg
        before = self.coverage
        self.coverage = self._fuse(depth)
        frames = len(self._obs_stack) - (1 if self._seen_maps is not None else 0)
        self._obs_stack[1:frames] = self._obs_stack[:frames - 1].copy()
        self._obs_stack[0] = gray
        self._put_seen_map()
        self.steps += 1
        self.path.append(self.pose)
        self.coverage_curve.append(self.coverage)
        terminated = self.coverage > self.terminal_coverage
        d_cov_pct = 100.0 * (self.coverage - before)
        terms = {"coverage": cfg.k_c * d_cov_pct, "movement": -cfg.k_x * moved, "step": -cfg.step_penalty,
                 "terminal": 0.0}
        if terminated:
            terms = {"coverage": 0.0, "movement": 0.0, "step": 0.0, "terminal": cfg.terminal_bonus}
        reward = float(sum(terms.values()))
        truncated = self.truncate and (not terminated) and self.steps >= cfg.max_steps
        return self._obs_stack.copy(), reward, terminated, truncated, self._info(terms, moved, d_cov_pct)

    @property
    def render_outputs(self) -> tuple[str, ...]:
        """What a step renders: luma, depth and the house mask; RGB too for ``render()``."""
        return ("gray", "depth", "mask", "rgb") if self.render_mode == "rgb_array" else ("gray", "depth", "mask")

    def frame_from(self, out: dict[str, np.ndarray], k: int) -> tuple[np.ndarray, np.ndarray]:
        """Observation frame and fusable depth from render ``out``'s ``k``-th view: the image in
        grayscale, resized to the observation size (box filter), as the paper did, or the depth
        image (``sensor`` depth, :func:`scanrl.sensors.depth_frame`); the ground is never fused."""
        if "rgb" in out:
            self._last_rgb = out["rgb"][k]
        s = self.cfg.image_size
        if self._depth_frames is not None:
            small = depth_frame(out["depth"][k], s, *self._depth_frames)
        else:
            small = gray_frame(out["gray"][k], s)
        return small, np.where(out["mask"][k], out["depth"][k], np.inf)

    def _put_seen_map(self) -> None:
        """With a ``+seen`` sensor, the seen map of the target as fused now into the last channel."""
        if self._seen_maps is None:
            return
        m = self._seen_maps.get(self.target.name)
        if m is None:
            m = self._seen_maps[self.target.name] = SeenMap(self.target.gt_points, self.target.middle_height,
                                                            self.cfg.image_size)
            while len(self._seen_maps) > 8:
                self._seen_maps.popitem(last=False)
        self._obs_stack[-1] = m.draw(self.grid.covered_points(), self.pose.azimuth_deg, self.pose.elevation_deg)

    def _info(self, reward_terms, moved: float, d_cov_pct: float = 0.0) -> dict[str, Any]:
        extra = {"coverage_reachable": self.coverage_reachable} if self.report_reachable else {}
        return {**extra, "coverage": self.coverage, "coverage_pct": 100.0 * self.coverage,
                "delta_coverage_pct": d_cov_pct, "pose": self.pose.as_array(), "position": self.pose.position(),
                "distance_moved": moved, "step": self.steps, "reward_terms": reward_terms,
                "house": self.target.name if self.target else None,
                "scale": self.target.scale if self.target else None}

    def render(self):
        if self.render_mode == "rgb_array":
            return self._last_rgb
        return None

    def reconstruction_points(self) -> np.ndarray:
        """(M, 3) surface points of the current reconstruction (scene units)."""
        return self.grid.surface_points()
