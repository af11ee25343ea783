"""Diff-DAgger's query rule (Lee et al., after sean1295/DiffDAgger), free of any policy.

The threshold is the alpha-quantile (alpha = 0.99) of the diffusion loss over the
dataset's own (observation, chunk) pairs, recomputed after every refit. During a rollout
each step appends ``loss > threshold`` to a window of the last ``window`` steps, and the
expert is queried as soon as at least ``patience`` of them exceed it (the reference:
patience 2, window = patience, i.e. two consecutive steps). The registered ``diffdagger``
method (robot tasks) reads this rule at every step of its rollout.
"""
from __future__ import annotations

from collections import deque
from typing import Iterable

import numpy as np

ALPHA, PATIENCE = 0.99, 2


def loss_threshold(dataset_losses: np.ndarray, alpha: float = ALPHA) -> float:
    losses = np.asarray(dataset_losses, float)
    if losses.size == 0:
        raise ValueError("the threshold needs the dataset's losses")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    return float(np.quantile(losses, alpha))


def first_query(losses: Iterable[float], threshold: float, patience: int = PATIENCE,
                window: int | None = None) -> int | None:
    """The step at which the expert is queried, or None if the rule never fires."""
    window = patience if window is None else window
    if patience < 1 or window < patience:
        raise ValueError(f"need 1 <= patience <= window, got {patience}, {window}")
    recent: deque[bool] = deque(maxlen=window)
    for step, loss in enumerate(losses):
        recent.append(float(loss) > threshold)
        if sum(recent) >= patience:
            return step
    return None
