"""CNN on image observations: (B, 3, H, W) uint8 -> (B, n_actions).

The conv has kernel = stride = ``patch``, so it is one matrix product over the image's
non-overlapping patches. The policy cuts (and scales to [0, 1]) the patches once per
call to ``tensor`` (once per fit for the whole training set) instead of convolving every
minibatch: the same function with the same parameters and initialisation as
``nn.Conv2d``, and a quarter cheaper per fit here (with index_select minibatches). The
members of the gates' ensembles are still fitted one after another: the step is bound by
the dense layer's matrix products, and five vmapped members measured no faster.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from diseil_ros.policies.base import DiscretePolicy, observation_tensor


def cut_patches(images: torch.Tensor, patch: int) -> torch.Tensor:
    """(B, C, H, W) -> (B, H/p * W/p, C*p*p): row-major patches, each laid out (C, p, p)
    like a conv kernel."""
    b, c, h, w = images.shape
    if h % patch or w % patch:
        raise ValueError(f"image side {h}x{w} is not a multiple of the patch {patch}")
    grid = images.reshape(b, c, h // patch, patch, w // patch, patch)
    return grid.permute(0, 2, 4, 1, 3, 5).reshape(b, (h // patch) * (w // patch), c * patch * patch)


class PatchConv(nn.Conv2d):
    """``nn.Conv2d(kernel_size = stride = patch)`` applied to ``cut_patches`` output:
    (B, P, C*p*p) -> (B, P, out_channels)."""

    def forward(self, patches: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        return nn.functional.linear(patches, self.weight.flatten(1), self.bias)


class CNNPolicy(DiscretePolicy):
    """A patchifying conv (kernel = stride = ``patch`` pixels), then two dense layers.

    With ``patch`` equal to the renderer's pixels per cell the conv embeds one cell per
    output position; the network still learns from raw pixels. Deeper 3x3 stacks were
    tried and generalised worse from 20 demonstrations.
    """

    patch = 3

    def tensor(self, observations: np.ndarray) -> torch.Tensor:
        images = observation_tensor(observations, self.obs_shape).to(self.device)
        return cut_patches(images / 255.0, self.patch)

    def build(self) -> nn.Module:
        channels, height, width = self.obs_shape
        h = self.config.hidden
        patch = self.patch
        positions = (height // patch) * (width // patch)
        body = nn.Sequential(PatchConv(channels, 16, kernel_size=patch, stride=patch), nn.ReLU(),
                             nn.Flatten())
        dense = nn.Linear(16 * positions, h)
        with torch.no_grad():
            # nn.Flatten of a conv's output is channel-major (c * P + p); the patch features
            # here are position-major (p * 16 + c). Permuting the initialised columns keeps
            # the conv network's initial function (and, AdamW being elementwise, its
            # training) without a transpose in every step, whose backward is slow here.
            dense.weight.copy_(dense.weight.reshape(h, 16, positions).transpose(1, 2).reshape(h, -1))
        return nn.Sequential(body, dense, nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
                             nn.Linear(h, self.n_actions))
