"""PPO on stable-baselines3: the conv stack shared by the policy and the value, each read
straight from its dense layer; the greedy policy exported as the most likely action."""
from __future__ import annotations

import torch
from stable_baselines3 import PPO
from torch import nn

MODEL_CLASS = PPO


def build(cfg, venv, policy_kwargs: dict, common_kwargs: dict) -> PPO:
    """A new PPO model for the :class:`~scanrl.agents.runconfig.TrainConfig` ``cfg`` (on-policy:
    ``cfg.off_policy`` does not apply)."""
    p = cfg.ppo
    # shared conv stack, then the policy logits and the value straight from its Dense layer
    policy_kwargs["net_arch"] = {"pi": [], "vf": []}
    return PPO("CnnPolicy", venv, learning_rate=p.learning_rate, n_steps=p.n_steps,
               batch_size=p.minibatch, n_epochs=p.epochs, gae_lambda=p.gae_lambda, clip_range=p.clip,
               ent_coef=p.ent_coef, policy_kwargs=policy_kwargs, **common_kwargs)


class LogitsHead(nn.Module):
    """uint8 (N, C, H, W) -> (action int64 (N,), logits float32 (N, A)): the policy's most likely action."""

    def __init__(self, policy: nn.Module):
        super().__init__()
        self.policy = policy

    def forward(self, obs: torch.Tensor):
        features = self.policy.extract_features(obs.float(), self.policy.pi_features_extractor)
        logits = self.policy.action_net(self.policy.mlp_extractor.forward_actor(features))
        return logits.argmax(dim=1), logits


def onnx_head(model: PPO) -> tuple[nn.Module, list[str]]:
    """The greedy policy as ONNX exports it: the most likely action and the logits."""
    return LogitsHead(model.policy).eval(), ["action", "logits"]
