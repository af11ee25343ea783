"""CNN on image observations: (B, 3, H, W) uint8 -> (B, n_actions).

Pixels are scaled to [0, 1] inside the network, so the dataset stays uint8.
"""
from __future__ import annotations

import torch
from torch import nn

from diseil_ros.policies.base import DiscretePolicy


class _Scale(nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x / 255.0


class CNNPolicy(DiscretePolicy):
    """A patchifying conv (kernel = stride = ``patch`` pixels), then two dense layers.

    With ``patch`` equal to the renderer's pixels per cell the conv embeds one cell per
    output position; the network still learns from raw pixels. Deeper 3x3 stacks were
    tried and generalised worse from 20 demonstrations.
    """

    patch = 3

    def build(self) -> nn.Module:
        channels, height, width = self.obs_shape
        h = self.config.hidden
        patch = self.patch
        body = nn.Sequential(
            _Scale(),
            nn.Conv2d(channels, 16, kernel_size=patch, stride=patch), nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            flat = body(torch.zeros(1, channels, height, width)).shape[1]
        return nn.Sequential(body, nn.Linear(flat, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
                             nn.Linear(h, self.n_actions))
