"""DDPG with the paper's settings on stable-baselines3: separate actor and critic learning
rates (SB3 gives both optimisers one rate) and Ornstein-Uhlenbeck exploration noise whose scale
is annealed linearly over a number of steps, drawn from its own seeded generator."""
from __future__ import annotations

import numpy as np
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import ActionNoise


class AnnealedOUNoise(ActionNoise):
    """Ornstein-Uhlenbeck noise in SB3's scaled action space ([-1, 1] per axis).

    ``x += theta * (mu - x) * dt + sigma_t * sqrt(dt) * N(0, 1)``, with ``sigma_t`` going
    linearly from ``sigma`` to ``sigma_min`` over ``anneal_steps`` env steps (keras-rl's annealed
    process, which the authors used). With ``n_envs`` > 1, one process per env: a call returns
    (n_envs, n_actions) and ``reset(indices)`` restarts the envs whose episodes ended.
    """

    def __init__(self, n_actions: int, sigma: float = 1.0, sigma_min: float = 0.1, theta: float = 0.15,
                 dt: float = 1e-2, anneal_steps: int = 1000, seed: int = 0, n_envs: int = 1):
        super().__init__()
        self.n_actions, self.sigma, self.sigma_min = n_actions, sigma, sigma_min
        self.theta, self.dt, self.anneal_steps = theta, dt, anneal_steps
        self.n_envs = n_envs
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.calls = 0
        self.x = np.zeros(self._shape)

    @property
    def _shape(self) -> tuple[int, ...]:
        return (self.n_actions,) if self.n_envs == 1 else (self.n_envs, self.n_actions)

    def current_sigma(self) -> float:
        frac = min(1.0, self.calls * self.n_envs / max(1, self.anneal_steps))
        return self.sigma + (self.sigma_min - self.sigma) * frac

    def __call__(self) -> np.ndarray:
        s = self.current_sigma()
        self.x = (
            self.x + self.theta * (0.0 - self.x) * self.dt + s * np.sqrt(self.dt) * self.rng.normal(size=self._shape)
        )
        self.calls += 1
        return self.x.astype(np.float32)

    def reset(self, indices=None) -> None:
        if indices is None or self.n_envs == 1:
            self.x = np.zeros(self._shape)
        else:
            self.x[list(indices)] = 0.0


class PaperDDPG(DDPG):
    """SB3 DDPG with ``actor_lr`` and ``critic_lr`` (the paper: 5e-6 and 5e-5)."""

    def __init__(self, *args, actor_lr: float = 5e-6, critic_lr: float = 5e-5, **kwargs):
        self.actor_lr, self.critic_lr = actor_lr, critic_lr
        super().__init__(*args, learning_rate=critic_lr, **kwargs)

    def _update_learning_rate(self, optimizers) -> None:
        # TD3.train passes [actor optimiser, critic optimiser]
        opts = optimizers if isinstance(optimizers, list) else [optimizers]
        for opt, lr in zip(opts, (self.actor_lr, self.critic_lr), strict=False):
            for group in opt.param_groups:
                group["lr"] = lr
        self.logger.record("train/actor_lr", self.actor_lr)
        self.logger.record("train/critic_lr", self.critic_lr)
