"""The backend interface Algorithm 1 runs over (``runner.loop``).

Two backends implement it: ``runner.in_process.InProcess`` calls the library directly;
``nodes.graph_backend.GraphBackend`` is a set of service proxies to the node graph and
records every round to its bag. Each also serves the round's ``Stages``
(``acquisition.base``), so any registered method runs through either.
"""
from __future__ import annotations

from typing import Protocol, TypeVar

import numpy as np

from diseil_ros.acquisition.base import Acquisition, Stages
from diseil_ros.core.records import RoundRecord, RunStart
from diseil_ros.core.types import Start
from diseil_ros.tasks.base import Task


class Demo(Protocol):
    """A demonstration as a backend holds it (a trajectory, or its message)."""

    @property
    def expert_steps(self) -> int: ...

    @property
    def success(self) -> bool: ...


DemoT = TypeVar("DemoT", bound=Demo)


class Backend(Protocol[DemoT]):
    task: Task  # samples configurations and names the held-out set; never steps here
    stages: Stages

    def demonstrate(self, round_index: int, start: Start) -> DemoT:
        """The expert's demonstration from ``start`` to the end of the episode."""

    def label_states(self, round_index: int, states: np.ndarray) -> DemoT:
        """The expert's actions at single privileged states (Q, P), no rollout (STAGGER)."""

    def goodness(self, demo: DemoT) -> float:
        """Mean per-step loss of the current policy on ``demo``, before it is trained on."""

    def fit(self, seed: int, demos: list[DemoT], new_dataset: bool = False) -> tuple[float, float]:
        """Add ``demos`` to D (a new D first with ``new_dataset``), refit from scratch with
        ``seed``; (eta, fit seconds)."""

    def evaluate(self, round_index: int, configs: np.ndarray) -> float:
        """Held-out success of the current policy from ``configs``."""

    def record_start(self, start: RunStart, d0: list[DemoT], expert_seconds: float,
                     fit_seconds: float, shared_seconds: float, eta: float,
                     elapsed: float) -> None:
        """Round 0 is done: D0 collected, the first fit and held-out evaluation."""

    def record_round(self, record: RoundRecord, acquisition: Acquisition, demo: DemoT,
                     eta_after: float, demonstrations_used: int, elapsed: float) -> None:
        """A round is done (its bag is written here, for the graph)."""

    def record_stop(self, round_index: int, demonstrations_used: int, eta: float,
                    reason: str, elapsed: float) -> None:
        """The loop stopped in this round without a demonstration."""
