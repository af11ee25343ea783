"""MLP on state observations: (B, Do) -> (B, n_actions)."""
from __future__ import annotations

import math

from torch import nn

from diseil_ros.policies.base import DiscretePolicy


class MLPPolicy(DiscretePolicy):
    stackable = True
    def build(self) -> nn.Module:
        h = self.config.hidden
        return nn.Sequential(
            nn.Flatten(), nn.Linear(math.prod(self.obs_shape), h), nn.ReLU(),
            nn.Linear(h, h), nn.ReLU(), nn.Linear(h, self.n_actions),
        )
