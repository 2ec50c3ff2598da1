"""A Scan-RL vector env as a stable-baselines3 ``VecEnv``, so that training collects from n envs
(in one process or sharded over processes) instead of SB3's one-env ``DummyVecEnv``.

SB3 wants an env reset in the step that ends its episode, with the last observation in
``info["terminal_observation"]``: the wrapped env runs in Gymnasium's SAME_STEP autoreset mode and
hands over its envs' own info dicts (``step_envs``), the final step's info for an env whose episode
ended (the reset's info is in ``reset_infos``, as SB3's own vector envs keep it).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from scanrl.agents.runconfig import COLLECTORS
from scanrl.vector import RayScanVecEnv, ScanVecEnv, ShardedScanVecEnv


class SB3VecEnv(VecEnv):
    """``num_envs`` Scan-RL envs for stable-baselines3.

    - ``num_envs``: envs stepped together (at least 1);
    - ``processes``: processes they are sharded over, the caller's included (1: all in this
      process, :class:`scanrl.vector.ScanVecEnv`; 0: one per core, at most one per env);
    - ``collector``: ``"processes"`` (those processes, on this machine) or ``"ray"`` (that many
      Ray actors instead, :class:`scanrl.vector.RayScanVecEnv`, on the cluster at ``ray_address``
      or a local Ray instance);
    - ``env_kwargs``: :class:`scanrl.env.ScanEnv`'s arguments (house ids and a config: they must
      pickle when ``processes`` > 1 or on Ray).

    Env ``i`` is seeded with ``seed + i`` by ``seed(seed)`` before the first reset, as SB3 seeds.
    """

    def __init__(self, num_envs: int, processes: int = 1, collector: str = "processes", ray_address: str = "",
                 **env_kwargs: Any):
        if num_envs < 1:
            raise ValueError(f"n_envs must be at least 1, got {num_envs}")
        if collector not in COLLECTORS:
            raise ValueError(f"collector must be one of {', '.join(COLLECTORS)}, got {collector!r}")
        same_step = AutoresetMode.SAME_STEP
        if collector == "ray":
            self.venv = RayScanVecEnv(num_envs, actors=processes or None, autoreset_mode=same_step,
                                      ray_address=ray_address or None, **env_kwargs)
        elif processes == 1 or num_envs == 1:
            self.venv = ScanVecEnv(num_envs, threads=1, autoreset_mode=same_step, **env_kwargs)
        else:
            self.venv = ShardedScanVecEnv(num_envs, processes=processes or None, autoreset_mode=same_step,
                                          **env_kwargs)
        self._render_mode = env_kwargs.get("render_mode")
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] or None   # one options dict for all envs (Gymnasium's vector reset)
        obs, self.reset_infos = self.venv.reset_envs(seed=seeds, options=options)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        # the envs' own info dicts: batching them into Gymnasium's arrays only to split them
        # again here cost more than the step's Python
        obs, rewards, term, trunc, infos, finals = self.venv.step_envs(self._actions)
        for i, (final_obs, final_info) in finals.items():
            self.reset_infos[i] = infos[i]
            infos[i] = {**final_info, "terminal_observation": final_obs}
        for i, info in enumerate(infos):
            info["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
        return obs, rewards.astype(np.float32), term | trunc, infos

    def close(self) -> None:
        self.venv.close()

    # SB3 asks these of a VecEnv; Scan-RL's envs are not wrapped and keep no per-env attributes
    # that training reads, so only render_mode is answered
    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if attr_name == "render_mode":
            return [self._render_mode] * len(self._get_indices(indices))
        raise AttributeError(f"SB3VecEnv does not forward attribute {attr_name!r} to its envs")

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"SB3VecEnv cannot set {attr_name!r} on its envs")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        raise AttributeError(f"SB3VecEnv cannot call {method_name!r} on its envs")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._get_indices(indices))
