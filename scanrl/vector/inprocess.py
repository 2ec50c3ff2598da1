"""A vectorised Scan-RL environment: N environments stepped together.

Envs that scan the same target in a step are rendered in one batched call (for ray casting,
one Embree launch for all their poses); fusion and scoring then run per env in a thread pool
(the numba kernels and open3d release the GIL). Rasterising envs (the default) gain nothing
from a batch, so with a pool each renders its own view there too.

Autoreset follows Gymnasium's default (next step: the step after an episode ends resets that env
and ignores its action) or, with ``autoreset_mode=SAME_STEP`` (what stable-baselines3 expects),
resets an env in the step that ends its episode and keeps the last observation and info in
``info["final_obs"]`` and ``info["final_info"]``.
"""
from __future__ import annotations

from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from groundwork.executor import default_workers
from scanrl.env import ScanEnv


def autoreset_mode_of(mode: AutoresetMode | str) -> AutoresetMode:
    """``mode`` as an :class:`AutoresetMode` (its name or value as a string will do); the modes a
    Scan-RL vector env implements are NEXT_STEP and SAME_STEP."""
    if isinstance(mode, str):
        by_name = {m.name.lower(): m for m in AutoresetMode} | {m.value.lower(): m for m in AutoresetMode}
        if mode.lower() not in by_name:
            raise ValueError(f"unknown autoreset mode {mode!r} (known: next_step, same_step)")
        mode = by_name[mode.lower()]
    if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        raise ValueError(f"Scan-RL vector envs autoreset on the NEXT_STEP or the SAME_STEP, not {mode}")
    return mode


def vector_infos(venv: VectorEnv, infos: list[dict], finals: dict[int, tuple[np.ndarray, dict]] | None = None
                 ) -> dict[str, Any]:
    """Gymnasium's vector convention, whole: every key of the per-env ``infos`` as an array over
    the envs, beside a boolean ``_key`` mask of the envs that set it (nested dicts alike); with
    ``finals`` (env -> (final_obs, final_info)), those two keys for the envs that ended."""
    out: dict[str, Any] = {}
    for i, info in enumerate(infos):
        out = venv._add_info(out, info, i)
    for i, (final_obs, final_info) in (finals or {}).items():
        out = venv._add_info(out, {"final_obs": final_obs, "final_info": final_info}, i)
    return out


class ScanVecEnv(VectorEnv):
    """``num_envs`` copies of :class:`scanrl.env.ScanEnv` built with the same arguments."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, threads: int | None = None, render_threads: int = 0,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **env_kwargs: Any):
        """``threads`` for fusion and scoring (default: one per core), ``render_threads`` for
        the ray cast (0: all cores), ``autoreset_mode`` NEXT_STEP or SAME_STEP."""

        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.metadata = {"autoreset_mode": autoreset_mode_of(autoreset_mode)}
        cache: OrderedDict = OrderedDict()
        self.envs = [ScanEnv(target_cache=cache, render_threads=render_threads, **env_kwargs) for _ in range(num_envs)]
        self.num_envs = num_envs
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        threads = threads or default_workers()
        self._pool = ThreadPoolExecutor(threads) if threads > 1 else None
        self._needs_reset = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        obs, infos = self.reset_envs(seed=seed, options=options)
        return obs, vector_infos(self, infos)

    def reset_envs(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """:meth:`reset` with the infos as one dict per env (a list), not batched."""
        seeds = seed if isinstance(seed, list) else [None if seed is None else seed + i for i in range(self.num_envs)]
        # one after another: parallel resets would each build a house that is not cached yet
        out = [e.reset(seed=seeds[i], options=options) for i, e in enumerate(self.envs)]
        self._needs_reset[:] = False
        return np.stack([o for o, _ in out]), [i for _, i in out]

    def step(self, actions):
        obs, rewards, term, trunc, infos, finals = self.step_envs(actions)
        return obs, rewards, term, trunc, vector_infos(self, infos, finals)

    def step_envs(self, actions):
        """:meth:`step` with the infos as one dict per env (a list), not batched, and the
        SAME_STEP autoreset's ends as ``{env: (final_obs, final_info)}``: what a shard sends its
        caller (a few small dicts pickle several times faster than the batched arrays) and what
        stable-baselines3 wants."""
        n = self.num_envs
        moved = np.zeros(n)
        active = [i for i in range(n) if not self._needs_reset[i]]
        for i in active:
            moved[i] = self.envs[i].move(actions[i])
        # a rasterised view costs the same alone as in a batch: with a pool, each env renders
        # its own there, beside the others' fusion. Ray casts batch per target, in one launch.
        own = self._pool is not None and all(self.envs[i].cfg.renderer == "raster" for i in active)
        groups: dict[int, list[int]] = {}
        if not own:
            for i in active:
                groups.setdefault(id(self.envs[i].target), []).append(i)
        frames: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for idx in groups.values():
            e0 = self.envs[idx[0]]
            poses = np.stack([self.envs[i].camera_pose() for i in idx])
            out = e0.target.scene.render(poses, e0.depth_camera, outputs=e0.render_outputs,
                                         nthreads=e0.render_threads, engine=e0.cfg.renderer)
            for k, i in enumerate(idx):
                frames[i] = self.envs[i].frame_from(out, k)

        # autoresets in this thread, like the resets above; fusion and scoring in the pool
        resets = {i: self.envs[i].reset() for i in range(n) if self._needs_reset[i]}
        finish = lambda i: self.envs[i].score(*(self.envs[i].view() if own else frames[i]), moved[i])  # noqa: E731
        done = dict(zip(active, self._pool.map(finish, active) if self._pool else map(finish, active), strict=False))
        results = [done[i] if i in done else (resets[i][0], 0.0, False, False, resets[i][1]) for i in range(n)]
        term = np.array([r[2] for r in results])
        trunc = np.array([r[3] for r in results])
        finals: dict[int, tuple[np.ndarray, dict]] = {}
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP:
            for i in np.flatnonzero(term | trunc):
                final_obs, reward, terminated, truncated, final_info = results[i]
                finals[int(i)] = final_obs, final_info
                obs_i, info_i = self.envs[i].reset()
                results[i] = (obs_i, reward, terminated, truncated, info_i)
        else:
            self._needs_reset = term | trunc
        obs = np.stack([r[0] for r in results])
        rewards = np.array([r[1] for r in results], dtype=np.float64)
        return obs, rewards, term, trunc, [r[4] for r in results], finals

    def close_extras(self, **kwargs) -> None:
        if self._pool:
            self._pool.shutdown(wait=False)
