"""DDPG with the paper's settings on stable-baselines3: separate actor and critic learning
rates (SB3 gives both optimisers one rate) and Ornstein-Uhlenbeck exploration noise whose scale
is annealed linearly over a number of steps, drawn from its own seeded generator."""
from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import ActionNoise, VectorizedActionNoise


class AnnealedOUNoise(ActionNoise):
    """Ornstein-Uhlenbeck noise in SB3's scaled action space ([-1, 1] per axis).

    ``x += theta * (mu - x) * dt + sigma_t * sqrt(dt) * N(0, 1)``, with ``sigma_t`` going
    linearly from ``sigma`` to ``sigma_min`` over ``anneal_steps`` env steps (keras-rl's annealed
    process, which the authors used). ``steps_per_call``: env steps a call stands for (with n envs,
    each env's process is called once per collection step of all n).
    """

    def __init__(self, n_actions: int, sigma: float = 1.0, sigma_min: float = 0.1, theta: float = 0.15,
                 dt: float = 1e-2, anneal_steps: int = 1000, seed: int = 0, steps_per_call: int = 1):
        super().__init__()
        self.n_actions, self.sigma, self.sigma_min = n_actions, sigma, sigma_min
        self.theta, self.dt, self.anneal_steps = theta, dt, anneal_steps
        self.steps_per_call = steps_per_call
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.calls = 0
        self.x = np.zeros(n_actions)

    def current_sigma(self) -> float:
        frac = min(1.0, self.calls * self.steps_per_call / max(1, self.anneal_steps))
        return self.sigma + (self.sigma_min - self.sigma) * frac

    def __call__(self) -> np.ndarray:
        s = self.current_sigma()
        self.x = (
            self.x + self.theta * (0.0 - self.x) * self.dt + s * np.sqrt(self.dt) * self.rng.normal(size=self.n_actions)
        )
        self.calls += 1
        return self.x.astype(np.float32)

    def reset(self) -> None:
        self.x = np.zeros(self.n_actions)


class VectorOUNoise(VectorizedActionNoise):
    """One :class:`AnnealedOUNoise` per env, env ``i``'s from seed ``seed + i`` (SB3's own
    vectorising deep-copies one process, which would give every env the same noise); a call
    returns (n_envs, n_actions), ``reset(indices)`` restarts the envs whose episodes ended."""

    def __init__(self, n_envs: int, n_actions: int, seed: int = 0, **kwargs):
        noises = [AnnealedOUNoise(n_actions, seed=seed + i, steps_per_call=n_envs, **kwargs) for i in range(n_envs)]
        super().__init__(noises[0], n_envs)
        self.noises = noises

    def current_sigma(self) -> float:
        return self.noises[0].current_sigma()

    @property
    def calls(self) -> int:
        return self.noises[0].calls

    @calls.setter
    def calls(self, value: int) -> None:
        for n in self.noises:
            n.calls = value


def annealed_ou_noise(n_envs: int, n_actions: int, **kwargs) -> ActionNoise:
    """The exploration noise of a DDPG run over ``n_envs`` envs."""
    return AnnealedOUNoise(n_actions, **kwargs) if n_envs == 1 else VectorOUNoise(n_envs, n_actions, **kwargs)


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


MODEL_CLASS = PaperDDPG


def build(cfg, venv, policy_kwargs: dict, common_kwargs: dict) -> PaperDDPG:
    """A new :class:`PaperDDPG` for the :class:`~scanrl.agents.runconfig.TrainConfig` ``cfg``."""
    d = cfg.ddpg
    # actor: conv stack -> tanh (scaled to the range by SB3); critic: conv stack -> 256 -> [action] -> 128 -> 1
    policy_kwargs["net_arch"] = {"pi": [], "qf": [128]}
    noise = annealed_ou_noise(venv.num_envs, venv.action_space.shape[0], sigma=d.ou_sigma,
                              sigma_min=d.ou_sigma_min, theta=d.ou_theta, anneal_steps=d.ou_anneal_steps,
                              seed=cfg.seed)
    return PaperDDPG("CnnPolicy", venv, actor_lr=d.actor_lr, critic_lr=d.critic_lr, action_noise=noise,
                     policy_kwargs=policy_kwargs,
                     **common_kwargs, **cfg.off_policy.algorithm_kwargs(cfg.n_envs))


def checkpoint_state(model: PaperDDPG) -> dict:
    """What a checkpoint keeps beside the model: how far the noise has annealed."""
    return {"noise_calls": getattr(model.action_noise, "calls", None)}


def restore_state(model: PaperDDPG, state: dict) -> None:
    """Take the noise's anneal back to where the checkpoint left it."""
    if state.get("noise_calls") is not None:
        model.action_noise.calls = int(state["noise_calls"])


class ActorHead(th.nn.Module):
    """uint8 (N, C, H, W) -> action float32 (N, D) in the env's units."""

    def __init__(self, actor: th.nn.Module, low: np.ndarray, high: np.ndarray):
        super().__init__()
        self.actor = actor
        self.register_buffer("low", th.as_tensor(low, dtype=th.float32))
        self.register_buffer("high", th.as_tensor(high, dtype=th.float32))

    def forward(self, obs: th.Tensor):
        a = self.actor(obs.float())   # tanh, in [-1, 1]
        return self.low + 0.5 * (a + 1.0) * (self.high - self.low)


def onnx_head(model: PaperDDPG) -> tuple[th.nn.Module, list[str]]:
    """The greedy policy as ONNX exports it: the actor's action in the env's units."""
    space = model.action_space
    return ActorHead(model.actor, space.low, space.high).eval(), ["action"]
