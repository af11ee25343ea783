"""The one interface every acquisition method implements.

Each round the runner hands a method a RoundContext (the current policy, eta, the
task, a seeded stream of fresh resets) and receives an Acquisition: where the expert's
demonstration starts, and a record of how that was decided. The method never calls the
expert itself, so every method shares the same expert, budget and retraining schedule.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from diseil_ros.tasks.base import Task

if TYPE_CHECKING:
    from diseil_ros.policies.base import DiscretePolicy


@dataclass
class RoundContext:
    round_index: int
    task: Task
    policy: "DiscretePolicy"
    obs_kind: str
    eta: float
    sample_resets: Callable[[int], np.ndarray]  # n -> (n, L) fresh collection configurations
    rng: np.random.Generator  # the method's own seeded stream
    dataset: Any = None  # D, for methods that fit their own models on it (gates, classifiers)
    fit_seed: int = 0  # the seed of the round's policy fit; auxiliary models derive theirs


@dataclass
class Acquisition:
    """Where the expert starts: a configuration reset, or a restored anchor state."""

    config: np.ndarray
    from_anchor: bool
    anchor_state: np.ndarray | None
    record: dict[str, Any] = field(default_factory=dict)  # JSON-serialisable round details
    timings: dict[str, float] = field(default_factory=dict)
    labelled_states: np.ndarray | None = None  # (Q, P) anchors: expert actions at single states


SCREENING_POOLS = 5
"""Pools of fresh resets a method screens in one round before it stops for lack of a
failure (DISEIL) or a query (the gates): the same search effort for every method, so no
method stops, and keeps its last refit, on less evidence than another."""


def no_failure_reason(rollouts_per_pool: int) -> str:
    return f"no failure in {SCREENING_POOLS} pools of {rollouts_per_pool} rollouts"


class AcquisitionMethod(ABC):
    name: str
    stop_reason: str | None = None  # why acquire() returned None


    @abstractmethod
    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        """Choose this round's demonstration, or None when no failure remains."""
