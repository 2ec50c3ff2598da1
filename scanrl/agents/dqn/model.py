"""DQN with the paper's options on stable-baselines3: double-DQN targets, MSE or Huber loss,
and an exponential epsilon decay per step (SB3's own DQN uses max-Q targets and a linear
schedule)."""
from __future__ import annotations

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import DQN


def double_dqn_targets(q_online_next: th.Tensor, q_target_next: th.Tensor, rewards: th.Tensor,
                       dones: th.Tensor, discounts: th.Tensor | float) -> th.Tensor:
    """TD targets of double DQN (van Hasselt et al. 2016), shape (B, 1).

    The online network picks the next action, the target network values it:
    ``r + (1 - done) * gamma * Q_target(s', argmax_a Q_online(s', a))``.
    ``q_*_next``: (B, n_actions); ``rewards``, ``dones``: (B, 1).
    """
    best = q_online_next.argmax(dim=1, keepdim=True)
    value = th.gather(q_target_next, dim=1, index=best)
    return rewards + (1.0 - dones) * discounts * value


def exponential_epsilon(step: int, start: float, decay: float, floor: float) -> float:
    """Epsilon after ``step`` env steps: ``max(floor, start * decay**step)``."""
    return max(floor, start * decay ** step)


class DoubleDQN(DQN):
    """SB3 DQN with ``double`` targets (default on), ``loss`` "mse" (the paper's) or "huber", and
    epsilon ``start * decay**step`` floored at ``exploration_final_eps``."""

    def __init__(self, *args, double: bool = True, loss: str = "mse", epsilon_decay: float = 0.999, **kwargs):
        if loss not in ("mse", "huber"):
            raise ValueError(f"loss must be 'mse' or 'huber', got {loss!r}")
        self.double = double
        self.loss = loss
        self.epsilon_decay = epsilon_decay
        super().__init__(*args, **kwargs)

    def _on_step(self) -> None:
        super()._on_step()
        self.exploration_rate = exponential_epsilon(self.num_timesteps, self.exploration_initial_eps,
                                                    self.epsilon_decay, self.exploration_final_eps)
        self.logger.record("rollout/exploration_rate", self.exploration_rate)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses = []
        for _ in range(gradient_steps):
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            discounts = data.discounts if getattr(data, "discounts", None) is not None else self.gamma
            with th.no_grad():
                q_target_next = self.q_net_target(data.next_observations)
                if self.double:
                    target = double_dqn_targets(self.q_net(data.next_observations), q_target_next,
                                                data.rewards, data.dones, discounts)
                else:
                    target = data.rewards + (1 - data.dones) * discounts * q_target_next.max(dim=1, keepdim=True)[0]
            current = th.gather(self.q_net(data.observations), dim=1, index=data.actions.long())
            loss = F.mse_loss(current, target) if self.loss == "mse" else F.smooth_l1_loss(current, target)
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", float(np.mean(losses)))


MODEL_CLASS = DoubleDQN


def build(cfg, venv, policy_kwargs: dict, common_kwargs: dict) -> DoubleDQN:
    """A new :class:`DoubleDQN` for the :class:`~scanrl.agents.runconfig.TrainConfig` ``cfg``."""
    d = cfg.dqn
    policy_kwargs["net_arch"] = []   # Dense features_dim in the extractor, then the Q-values
    return DoubleDQN("CnnPolicy", venv, learning_rate=d.learning_rate, double=d.double, loss=d.loss,
                     exploration_initial_eps=d.epsilon_start, exploration_final_eps=d.epsilon_min,
                     epsilon_decay=d.epsilon_decay, max_grad_norm=10.0,
                     # a soft update every collection step (SB3 divides the interval by n_envs)
                     target_update_interval=cfg.n_envs,
                     policy_kwargs=policy_kwargs,
                     **common_kwargs, **cfg.off_policy.algorithm_kwargs(cfg.n_envs))


class QHead(th.nn.Module):
    """uint8 (N, C, H, W) -> (action int64 (N,), q_values float32 (N, A))."""

    def __init__(self, q_net: th.nn.Module):
        super().__init__()
        self.q_net = q_net

    def forward(self, obs: th.Tensor):
        q = self.q_net(obs.float())   # SB3 divides image observations by 255 inside
        return q.argmax(dim=1), q


def onnx_head(model: DoubleDQN) -> tuple[th.nn.Module, list[str]]:
    """The greedy policy as ONNX exports it: the argmax action and the Q-values."""
    return QHead(model.q_net).eval(), ["action", "q_values"]
