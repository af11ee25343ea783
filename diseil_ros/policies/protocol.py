"""The one interface every policy implements (robomimic style), free of torch so that the
method's layers can name it without loading a network library.

Shapes, for B observations of one task:
- observations: (B, *obs_shape), float32 state vectors (B, Do) or uint8 images (B, 3, H, W);
- actions: (B,) int64 for a discrete task, (B, A) float64 for a continuous one;
- targets: what one trajectory's actions (T, ...) train the policy on, ``targets(actions)``:
  the actions themselves (discrete, (T,)), or (T, H, A) action chunks of H = ``chunk``
  steps that never cross the trajectory's end (diffusion);
- losses: (B,) float64, the per-step loss DISEIL flags failures by (the NLL of the action
  taken, or the denoising loss of the executed chunk).
"""
from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class FitResult(Protocol):
    @property
    def training_losses(self) -> np.ndarray:
        """(N,) per-sample loss on the training set after fitting (eta is its quantile)."""

    @property
    def seconds(self) -> float: ...


class Policy(Protocol):
    kind: str  # "discrete" or "continuous"
    deterministic: bool  # the same observation always gets the same action
    stackable: bool  # several members fit in one vmapped loop (policies.stacked)
    net: Any  # the fitted network, None before the first fit

    def fit(self, observations: np.ndarray, targets: np.ndarray, seed: int) -> FitResult:
        """Train from scratch on (observations (N, ...), targets (N, ...)) with ``seed``."""

    def act(self, observations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(actions (B, ...), their per-step losses (B,))."""

    def predict(self, observations: np.ndarray) -> np.ndarray:
        """Actions (B, ...) without their loss (held-out evaluation, the screens)."""

    def loss(self, observations: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Per-step loss (B,) of given targets (B, ...) at the observations."""

    def targets(self, actions: np.ndarray) -> np.ndarray:
        """What one trajectory's actions (T, ...) train this policy on (T, ...)."""
