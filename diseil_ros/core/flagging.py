"""Perceive, first half: where a failed episode starts to fail (eq:flag).

t*_i = min{t : l_u > eta for all u in [t, t+K-1]}, and argmax_t l_t when no such t
exists. eta is a quantile of the policy's own training-loss distribution and is
recomputed after every refit. Read step by step (``StreamingFlag``) the same rule is
Diff-DAgger's query gate: it fires at the step t* + K - 1 that completes the run.
"""
from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np


@dataclass(frozen=True)
class FlagResult:
    """The flagged step of one loss trace."""

    t_star: int
    crossed: bool  # False when t_star is the argmax fallback
    peak_loss: float


class StreamingFlag:
    """eq:flag one step at a time: ``update`` is True at every step that completes (or
    continues) a run of ``run_length`` consecutive losses strictly above ``eta``."""

    def __init__(self, eta: float, run_length: int) -> None:
        if run_length < 1:
            raise ValueError(f"run_length K must be >= 1, got {run_length}")
        self.eta, self.run_length, self.run = float(eta), int(run_length), 0

    def update(self, loss: float) -> bool:
        self.run = self.run + 1 if float(loss) > self.eta else 0
        return self.run >= self.run_length


def flag_step(losses: Sequence[float] | np.ndarray, eta: float, run_length: int) -> FlagResult:
    """First step whose loss stays strictly above ``eta`` for ``run_length`` steps.

    A run must fit inside the trace; when none does (including traces shorter than
    ``run_length``) the step of the largest loss is returned with ``crossed=False``.
    Ties in the fallback go to the earliest step.
    """
    trace = np.asarray(losses, dtype=float)
    if trace.ndim != 1 or trace.size == 0:
        raise ValueError(f"a loss trace must be a non-empty 1-D sequence, got shape {trace.shape}")
    if run_length < 1:
        raise ValueError(f"run_length K must be >= 1, got {run_length}")
    if not np.all(np.isfinite(trace)):
        raise ValueError("a loss trace must be finite")
    peak = float(trace.max())
    rule = StreamingFlag(eta, run_length)
    for step, loss in enumerate(trace):
        if rule.update(loss):
            return FlagResult(step - run_length + 1, True, peak)
    return FlagResult(int(np.argmax(trace)), False, peak)


def calibrate_threshold(training_losses: Sequence[float] | np.ndarray, quantile: float) -> float:
    """eta: the ``quantile`` of the per-sample losses of the policy on its training set."""
    values = np.asarray(training_losses, dtype=float).ravel()
    if values.size == 0:
        raise ValueError("cannot calibrate eta on an empty training-loss distribution")
    if not 0.0 < quantile < 1.0:
        raise ValueError(f"the eta quantile must lie in (0, 1), got {quantile}")
    return float(np.quantile(values, quantile))
