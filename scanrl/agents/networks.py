"""Feature extractors for the (frame_stack, 84, 84) uint8 observation.

``paper``: the authors' network, stride-1 "same" convolutions, each followed by 2x2 max-pooling
(Conv 32 8x8, Conv 64 4x4, Conv 64 3x3), then Dense 256. ``nature``: the strided Nature-CNN
(Conv 32 8x8/4, Conv 64 4x4/2, Conv 64 3x3/1), then Dense 256. ``light``: the same strides with
half the channels. The strided network's
gradient step is far cheaper on a CPU, where the paper's stride-1 convolutions run over full-size
feature maps (``perf/agents.py`` measures both), so ``nature`` is the default.
"""
from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from scanrl.agents.runconfig import EXTRACTORS


def _same(in_ch: int, out_ch: int, k: int) -> list[nn.Module]:
    # explicit padding instead of padding="same": even kernels pad asymmetrically, which the
    # ONNX exporter and runtime then see as one plain Pad + Conv
    lo, hi = (k - 1) // 2, k // 2
    return [nn.ZeroPad2d((lo, hi, lo, hi)), nn.Conv2d(in_ch, out_ch, k), nn.ReLU(), nn.MaxPool2d(2)]


class PaperCNN(BaseFeaturesExtractor):
    """The paper's stack: 3 stride-1 convolutions with max-pooling, Dense ``features_dim``."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 256):
        super().__init__(observation_space, features_dim)
        c = observation_space.shape[0]
        self.cnn = nn.Sequential(*_same(c, 32, 8), *_same(32, 64, 4), *_same(64, 64, 3), nn.Flatten())
        with torch.no_grad():
            n = self.cnn(torch.zeros(1, *observation_space.shape)).shape[1]
        self.linear = nn.Sequential(nn.Linear(n, features_dim), nn.ReLU())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.linear(self.cnn(obs))


class StridedCNN(BaseFeaturesExtractor):
    """Nature-CNN strides (8/4, 4/2, 3/1) with ``width`` x (32, 64, 64) channels, Dense
    ``features_dim``."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 256, width: float = 1.0):
        super().__init__(observation_space, features_dim)
        c = observation_space.shape[0]
        a, b = int(32 * width), int(64 * width)
        self.cnn = nn.Sequential(nn.Conv2d(c, a, 8, stride=4), nn.ReLU(), nn.Conv2d(a, b, 4, stride=2), nn.ReLU(),
                                 nn.Conv2d(b, b, 3, stride=1), nn.ReLU(), nn.Flatten())
        with torch.no_grad():
            n = self.cnn(torch.zeros(1, *observation_space.shape)).shape[1]
        self.linear = nn.Sequential(nn.Linear(n, features_dim), nn.ReLU())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.linear(self.cnn(obs))


class LightCNN(StridedCNN):
    """The Nature strides with half the channels (16, 32, 32): a cheaper gradient step."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 256):
        super().__init__(observation_space, features_dim, width=0.5)


def extractor_class(name: str) -> type[BaseFeaturesExtractor]:
    known = {"paper": PaperCNN, "nature": StridedCNN, "light": LightCNN}
    if name not in known:
        raise ValueError(f"unknown feature extractor {name!r} (known: {', '.join(EXTRACTORS)})")
    return known[name]
