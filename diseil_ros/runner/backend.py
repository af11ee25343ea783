"""The backend interface Algorithm 1 runs over (``runner.loop``).

Two backends implement it: ``runner.in_process.InProcess`` calls the library directly;
``graph.backend.GraphBackend`` is a set of service proxies to the node graph and
records every round to its bag. Each also serves the round's ``Stages``
(``acquisition.base``), so any registered method runs through either.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

import numpy as np

from diseil_ros.acquisition.base import Acquisition, Stages
from diseil_ros.core.records import Checkpoint, HeldOut, RoundRecord, RunStart
from diseil_ros.core.types import Start
from diseil_ros.tasks.base import Task


class Demo(Protocol):
    """A demonstration as a backend holds it (a trajectory, or its message), and who
    taught it."""

    @property
    def expert_steps(self) -> int: ...

    @property
    def success(self) -> bool: ...

    @property
    def taught_by(self) -> str:
        """"scripted" (the oracle) or the teacher who answered."""

    @property
    def teacher_seconds(self) -> float | None:
        """A teacher's seconds, from the request shown to the demonstration's end; None
        where the expert's seconds as the loop measured them stand."""

    @property
    def decision_seconds(self) -> float:
        """A teacher's seconds from the request shown to the answer."""


DemoT = TypeVar("DemoT", bound=Demo)


class Backend(Protocol[DemoT]):
    task: Task[Any]  # samples configurations and names the held-out set; never steps here
    stages: Stages

    def demonstrate(self, round_index: int, start: Start, max_steps: int | None = None) -> DemoT:
        """The expert's demonstration from ``start`` to the end of the episode."""

    def label_states(self, round_index: int, states: np.ndarray) -> DemoT:
        """The expert's actions at single privileged states (Q, P), no rollout (STAGGER)."""

    def visited_states(self, demo: DemoT) -> np.ndarray:
        """(T, P) the privileged states ``demo`` visited, one per step (the coverage
        record's source); (0, 0) for a demonstration recorded without them."""

    def goodness(self, demo: DemoT) -> float:
        """Mean per-step loss of the current policy on ``demo``, before it is trained on."""

    def fit(self, seed: int, demos: list[DemoT], new_dataset: bool = False) -> tuple[float, float]:
        """Add ``demos`` to D (a new D first with ``new_dataset``), refit from scratch with
        ``seed``; (eta, fit seconds)."""

    def evaluate(self, round_index: int, configs: np.ndarray) -> HeldOut:
        """The current policy's outcome from each of ``configs``."""

    def record_start(self, start: RunStart, d0: list[DemoT], heldout: HeldOut,
                     expert_seconds: float, fit_seconds: float, shared_seconds: float,
                     checkpoint: Checkpoint, elapsed: float) -> None:
        """Round 0 is done: D0 collected, the first fit and held-out evaluation."""

    def record_round(self, record: RoundRecord, acquisition: Acquisition, demo: DemoT,
                     heldout: HeldOut, checkpoint: Checkpoint, elapsed: float) -> None:
        """A round is done (its bag is written here): the method's evidence, the
        demonstration and the evaluation after the refit, as the round's stages returned
        them, so a backend keeps nothing of a round between calls; ``checkpoint`` holds
        eta after the refit and the demonstrations used."""

    def record_stop(self, round_index: int, demonstrations_used: int, eta: float,
                    reason: str, elapsed: float) -> None:
        """The loop stopped in this round without a demonstration."""


class RoundLost(RuntimeError):
    """The round in progress cannot finish (a node it needed died) and the backend has
    recovered (the node restarted): the loop runs the round again from its start, with D,
    the seed streams and the memory as they were when it began."""


class TeacherAbsent(RuntimeError):
    """The teacher did not demonstrate within ``teacher.idle_timeout_s``: the run stops
    early, nothing spent, and can be resumed when the teacher is back."""


@dataclass
class Resume(Generic[DemoT]):
    """A run read back from its bags, to continue (``runner.loop.run_loop``)."""

    start: RunStart
    rounds: list[RoundRecord]  # the rounds that finished, in order
    initial_success_rate: float
    initial_shared_seconds: float
    elapsed_seconds: float  # the run's wall time when its last finished round closed
    checkpoint: Checkpoint  # what the last finished round carried into the next
    demos: list[DemoT]  # D: D0, then one demonstration per finished round
