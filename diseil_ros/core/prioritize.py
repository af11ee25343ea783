"""Prioritize: the cluster memory and the target mode (eq:target).

Memory-adjusted severity, the formula this package uses (the paper names the weight
lambda, a recency discount and a kernel bandwidth but not the formula):

    L^M_C = L_C * (1 - lambda * max_m  gamma^(r - r_m - 1) * exp(-||z_C - z_m||^2 / (2 h^2)))

where L_C is the mode's mean peak loss, r the current round, and each memory entry m
holds the task-space centroid of a mode corrected in round r_m. z_C and z_m are both
standardized with the *current* round's per-dimension mean and scale, so h is in units
of today's failure spread and the descriptor's mixed units (cells, fractions, metres)
do not matter. Why this shape:
- multiplicative, so lambda = 0 gives back L_C exactly (study A1) and the adjusted
  severity stays on the loss scale that the |C| >= |C*| - 1 candidates compete on;
- the max over entries, not a sum, so the discount is bounded by lambda and the nearest,
  most recent correction decides; correcting one region twice does not push it below zero;
- gamma^(r - r_m - 1) gives the mode corrected in the previous round the full weight
  lambda and lets older corrections fade, so a region that keeps failing comes back.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from diseil_ros.core.types import FailureMode, Partition


@dataclass(frozen=True)
class MemoryEntry:
    centroid: np.ndarray  # task-space centroid of the corrected mode
    mean_peak_loss: float
    round_index: int


@dataclass
class ClusterMemory:
    """The per-task memory M of corrected modes."""

    weight: float = 0.5  # lambda
    recency: float = 0.8  # gamma
    bandwidth: float = 1.0  # h, in standardized units
    entries: list[MemoryEntry] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not 0.0 <= self.weight <= 1.0:
            raise ValueError(f"memory weight lambda must lie in [0, 1], got {self.weight}")
        if not 0.0 < self.recency <= 1.0:
            raise ValueError(f"memory recency gamma must lie in (0, 1], got {self.recency}")
        if self.bandwidth <= 0.0:
            raise ValueError(f"memory bandwidth h must be > 0, got {self.bandwidth}")

    def add(self, mode: FailureMode, round_index: int) -> None:
        self.entries.append(
            MemoryEntry(np.asarray(mode.centroid, float).copy(), mode.mean_peak_loss, round_index)
        )

    def similarity(self, centroid: np.ndarray, mean: np.ndarray, scale: np.ndarray,
                   round_index: int) -> float:
        """max_m gamma^(r - r_m - 1) * kernel, in [0, 1]; 0 with an empty memory."""
        if not self.entries:
            return 0.0
        z = (np.asarray(centroid, float) - mean) / scale
        best = 0.0
        for entry in self.entries:
            age = max(0, round_index - entry.round_index - 1)
            zm = (entry.centroid - mean) / scale
            kernel = float(np.exp(-np.sum((z - zm) ** 2) / (2.0 * self.bandwidth**2)))
            best = max(best, (self.recency**age) * kernel)
        return best

    def adjusted_severity(self, mode: FailureMode, partition: Partition, round_index: int) -> float:
        sim = self.similarity(mode.centroid, partition.mean, partition.scale, round_index)
        return mode.mean_peak_loss * (1.0 - self.weight * sim)


def largest_mode(modes: list[FailureMode]) -> FailureMode:
    """C*: the largest mode; ties by higher mean peak loss, then by lower index."""
    if not modes:
        raise ValueError("no modes to choose from")
    return max(modes, key=lambda m: (m.size, m.mean_peak_loss, -m.index))


def select_target(partition: Partition, memory: ClusterMemory, round_index: int) -> FailureMode:
    """C_tgt = argmax of L^M_C over modes with |C| >= |C*| - 1.

    Sets ``adjusted_severity`` on every mode (it is recorded even for non-candidates).
    Ties go to the larger mode, then to the lower index.
    """
    for mode in partition.modes:
        mode.adjusted_severity = memory.adjusted_severity(mode, partition, round_index)
    star = largest_mode(partition.modes)
    candidates = [m for m in partition.modes if m.size >= star.size - 1]
    return max(candidates, key=lambda m: (m.adjusted_severity, m.size, -m.index))


TargetRule = Literal["severity", "size_sampled", "size_severity_sampled", "uniform_mode"]
TARGET_RULES: tuple[str, ...] = get_args(TargetRule)
"""How the target mode is chosen. ``severity`` is eq:target (above); the others draw it:

- ``size_sampled``: P(C) = |C| / N, the mode of a failure drawn uniformly (what A2's
  uniform failure pick does to the modes);
- ``size_severity_sampled``: P(C) proportional to |C| * L^M_C, the memory-adjusted
  severity weighting the draw;
- ``uniform_mode``: P(C) = 1 / k, variety across rounds without the size weighting.
"""


def choose_target(partition: Partition, memory: ClusterMemory, round_index: int,
                  rule: TargetRule = "severity",
                  rng: np.random.Generator | None = None) -> FailureMode:
    """C_tgt by ``rule``; a drawn rule needs ``rng``. Every mode's ``adjusted_severity`` is
    set whatever the rule (it is recorded)."""
    if rule not in TARGET_RULES:
        raise ValueError(f"unknown target rule {rule!r}; use one of {TARGET_RULES}")
    if rule == "severity":
        return select_target(partition, memory, round_index)
    if rng is None:
        raise ValueError(f"the {rule} target rule draws, and needs a generator")
    modes = partition.modes
    for mode in modes:
        mode.adjusted_severity = memory.adjusted_severity(mode, partition, round_index)
    return modes[int(rng.choice(len(modes), p=draw_probabilities(modes, rule)))]


def draw_probabilities(modes: list[FailureMode], rule: TargetRule) -> np.ndarray:
    """P(C) of each mode under a drawn rule (when every weight is zero: by size)."""
    weights = np.array([target_weight(m, rule) for m in modes], float)
    if not np.all(np.isfinite(weights)) or weights.sum() <= 0:
        weights = np.array([float(m.size) for m in modes])
    probabilities: np.ndarray = weights / weights.sum()
    return probabilities


def target_weight(mode: FailureMode, rule: TargetRule) -> float:
    """A mode's unnormalised probability under a drawn rule."""
    if rule == "size_sampled":
        return float(mode.size)
    if rule == "size_severity_sampled":
        return float(mode.size) * max(0.0, float(mode.adjusted_severity or 0.0))
    return 1.0


_DRAWN_BY = {"size_sampled": "P proportional to its size",
             "size_severity_sampled": "P proportional to size x memory-adjusted severity",
             "uniform_mode": "every mode equally likely"}
RIVALS_SHOWN = 4


def target_reason(partition: Partition, target: FailureMode, rule: TargetRule) -> str:
    """Why ``target`` was chosen, in words: the rule's terms for it and the scores of the
    modes it competed with (at most ``RIVALS_SHOWN``, best first). The modes' adjusted
    severities must be set, as ``choose_target`` leaves them."""
    modes = partition.modes
    n = sum(m.size for m in modes)
    def severity(m: FailureMode) -> float:
        return float(m.adjusted_severity if m.adjusted_severity is not None else m.mean_peak_loss)
    head = (f"mode {target.index}: {target.size} of {n} failures, severity "
            f"{target.mean_peak_loss:.2f}, memory-adjusted {severity(target):.2f}")
    if not partition.clustered:
        head += " (too few failures to cluster: each is its own mode)"
    if rule == "severity":
        floor = largest_mode(modes).size - 1
        eligible = [m for m in modes if m.size >= floor]
        why = (f"the highest memory-adjusted severity of the {len(eligible)} mode(s) with at "
               f"least {floor} failures")
        rivals = sorted((m for m in eligible if m is not target), key=severity, reverse=True)
        scores = [f"mode {m.index} {severity(m):.2f} ({m.size})" for m in rivals]
        left_out = len(modes) - len(eligible)
        tail = f"; {left_out} smaller mode(s) not candidates" if left_out else ""
    else:
        p = dict(zip((m.index for m in modes), draw_probabilities(modes, rule)))
        why = f"drawn with probability {p[target.index]:.2f} ({_DRAWN_BY[rule]})"
        rivals = sorted((m for m in modes if m is not target), key=lambda m: -p[m.index])
        scores = [f"mode {m.index} {p[m.index]:.2f}" for m in rivals]
        tail = ""
    shown = "; against " + ", ".join(scores[:RIVALS_SHOWN]) if scores else "; the only mode"
    more = f" and {len(scores) - RIVALS_SHOWN} more" if len(scores) > RIVALS_SHOWN else ""
    return f"{head}: {why}{shown}{more}{tail}"
