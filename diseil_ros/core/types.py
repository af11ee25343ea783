"""Records that cross the stages of a round."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


EPISODE_ID_MAX = 2**32 - 1
"""Episode ids are uint32 wherever they are recorded (FailureRecord, Prescription): an id
beyond this cannot be cited, and is refused where it comes in."""

@dataclass
class Failure:
    """One failed episode of a round, after flagging (Perceive).

    ``anchor_state`` is the task's privileged state at ``t_star`` (what a SELECT
    prescription restores); ``start_config`` is the configuration the episode was reset to.
    """

    episode_id: int
    start_config: np.ndarray
    loss_trace: np.ndarray
    t_star: int
    crossed: bool
    anchor_state: np.ndarray
    descriptor: np.ndarray
    episode_length: int
    root_cause: str | None = None
    phase: str | None = None
    final_state: np.ndarray | None = None  # privileged state when the episode ended
    states: np.ndarray | None = None  # (T, P) privileged state before each step
    actions: np.ndarray | None = None  # (T,) discrete or (T, A) continuous: the policy's
    true_cause: str | None = None  # ground truth from the privileged trajectory, where the
    true_phase: str | None = None  # task has an oracle for it (Task.failure_cause)

    @property
    def peak_loss(self) -> float:
        return float(np.max(self.loss_trace))


@dataclass
class FailureMode:
    """A cluster of failures (eq:kstar) with the statistics prioritisation uses.

    ``members`` are indices into the round's failure list; ``representative`` is the
    member closest to the cluster mean in standardized descriptor space.
    """

    index: int
    members: list[int]
    centroid: np.ndarray  # mean descriptor in task space
    standardized_centroid: np.ndarray
    mean_peak_loss: float
    representative: int
    label: str | None = None
    adjusted_severity: float | None = None

    @property
    def size(self) -> int:
        return len(self.members)


@dataclass
class Partition:
    """The modes of one round and how they were found."""

    modes: list[FailureMode]
    standardized: np.ndarray  # N x d, the space the clustering ran in
    mean: np.ndarray
    scale: np.ndarray
    k: int
    clustered: bool  # False when N < min_to_cluster (one singleton per failure)
    silhouette: float | None
    silhouette_by_k: dict[int, float] = field(default_factory=dict)

    def mode_of(self, failure_index: int) -> FailureMode:
        for mode in self.modes:
            if failure_index in mode.members:
                return mode
        raise KeyError(failure_index)


@dataclass
class Allocation:
    """The outcome of the allocation stage: the partition, the target, and S."""

    partition: Partition
    target: FailureMode
    largest: FailureMode
    context: list[int]  # failure indices of S, in context order
    target_reason: str = ""  # why the target was chosen, in words (prioritize.target_reason)


@dataclass(frozen=True)
class Start:
    """Where an episode begins: a configuration reset, or an anchored state at step t*.

    ``config`` is always the configuration xi the episode was (or would be) reset to;
    ``anchor_state`` is the task's privileged state to restore instead, reached at
    ``anchor_step`` of an earlier episode from that configuration (SELECT, a gate's query).
    """

    config: np.ndarray
    anchor_state: np.ndarray | None = None
    anchor_step: int = 0

    @property
    def from_anchor(self) -> bool:
        return self.anchor_state is not None

    @staticmethod
    def at(failure: Failure) -> Start:
        """The anchored state of a recorded failure at its t*."""
        return Start(np.asarray(failure.start_config, float),
                     np.asarray(failure.anchor_state, float), int(failure.t_star))
