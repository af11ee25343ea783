"""The one interface every acquisition method implements.

Each round the runner hands a method a RoundContext (eta, the fit seed, a seeded stream of
fresh resets, the method's own random stream, and the round's ``Stages``) and receives an
Acquisition: where the expert starts and how that was decided. A method never calls the
expert itself, so every method shares the same expert, budget and retraining schedule.

``Stages`` are the steps of a round that run where their state lives: screening rollouts
and flagging, partition with the cluster memory, the prescription loop with its store, a
watched rollout with a gate's models. The in-process backend runs them in this process;
the graph backend calls the nodes that own them. A method is written once against them.
"""
from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Protocol
from collections.abc import Callable, Sequence

import numpy as np

from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.prescribe import Prescription
from diseil_ros.core.prioritize import ClusterMemory
from diseil_ros.core.records import CallCost, Query
from diseil_ros.core.types import Allocation, Failure, Start

SCREENING_POOLS = 5
"""Pools of fresh resets a method screens in one round before it stops for lack of a
failure (DISEIL) or a query (the gates): the same search effort for every method, so no
method stops, and keeps its last refit, on less evidence than another."""


def no_failure_reason(rollouts_per_pool: int) -> str:
    return f"no failure in {SCREENING_POOLS} pools of {rollouts_per_pool} rollouts"


@dataclass(frozen=True)
class WatchResult:
    """What a watch found on one watched rollout (``found`` False: nothing).

    ``states`` holds the start(s) handed to the expert: one anchored state for a gate's
    query (``episode``'s state at ``step``), the labelled states for STAGGER (the first
    visited by ``episode`` at ``step``).
    """

    found: bool
    episode: int = 0
    step: int = 0
    signal: float = 0.0
    candidates: int = 0
    n_failed: int = 0
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    episode_failed: bool = False  # the learner, left to finish ``episode``, failed it


@dataclass
class StageSeconds:
    """Where an acquisition's time went: rolling the policy out, and the method's own work
    (flagging, partition, prescription, a gate's models)."""

    rollout_seconds: float = 0.0
    method_seconds: float = 0.0

    def __add__(self, other: StageSeconds) -> StageSeconds:
        return StageSeconds(self.rollout_seconds + other.rollout_seconds,
                            self.method_seconds + other.method_seconds)


@dataclass(frozen=True)
class Sent:
    """A round's evidence as the messages that crossed the node graph, each stamped when
    it arrived, so the round's bag holds exactly what was sent (``graph.backend``). Empty
    in process: there the recorder encodes the core values (``recording.encode``), as the
    nodes do before they send them."""

    failures: tuple[object, ...] = ()  # FailureRecord, as the failure monitor flagged them
    mode_set: object | None = None  # ModeSet, from the clusterer
    prescription: object | None = None  # Prescription, from the prescriber
    calls: tuple[object, ...] = ()  # ReasoningCall, the prescriber's model calls

    def __or__(self, other: Sent) -> Sent:
        """Both stages' messages; where both sent one kind, ``other``'s."""
        return Sent(other.failures or self.failures,
                    other.mode_set if other.mode_set is not None else self.mode_set,
                    other.prescription if other.prescription is not None else self.prescription,
                    other.calls or self.calls)


@dataclass
class Screened:
    """A screening rollout's flagged failures, and what the rollout and the flagging took."""

    failures: list[Failure]
    seconds: StageSeconds = field(default_factory=StageSeconds)
    sent: Sent = Sent()


@dataclass
class Allocated:
    """A round's partition, priorities and context set (``Stages.allocate``)."""

    allocation: Allocation
    sent: Sent = Sent()


@dataclass
class Prescribed:
    """The accepted prescription and the model calls that led to it."""

    prescription: Prescription
    calls: Sequence[CallCost] = ()
    sent: Sent = Sent()


class Stages(Protocol):
    def screen(self, round_index: int, pool: int, configs: np.ndarray, eta: float) -> Screened:
        """Roll the policy out from ``configs``, flag and describe every failed episode."""

    def allocate(self, round_index: int, screened: Screened,
                 memory: ClusterMemory) -> Allocated:
        """Partition ``screened``'s failures, prioritise with the cluster memory ``memory``
        (the run's, which the loop carries from round to round), add the target to it,
        build the context set."""

    def prescribe(self, round_index: int, allocated: Allocated, screened: Screened,
                  coverage: CoverageRecord) -> Prescribed:
        """The propose-verify-revise loop, given what D already demonstrates; the
        prescription and the model calls it made."""

    def prepare_watch(self, round_index: int, fit_seed: int) -> None:
        """Fit the method's watch (a gate's models) on D under the round's policy."""

    def watched_rollout(self, round_index: int, pool: int, configs: np.ndarray) -> WatchResult:
        """Roll the policy out from ``configs`` with the method's watch reading every step."""


@dataclass
class RoundContext:
    round_index: int
    eta: float
    fit_seed: int  # the seed of the round's policy fit; auxiliary models derive theirs
    stages: Stages
    sample_resets: Callable[[int], np.ndarray]  # n -> (n, L) fresh collection configurations
    rng: np.random.Generator  # the method's own seeded stream
    rollouts_per_pool: int = 1
    memory: ClusterMemory = field(default_factory=ClusterMemory)  # M, the run's
    coverage: CoverageRecord = field(default_factory=CoverageRecord)  # what D demonstrates


@dataclass
class Acquisition:
    """Where the expert starts (``prescription.start``), or the states it labels, and the
    evidence of the decision that the round's record and bag keep."""

    prescription: Prescription
    failures: list[Failure] | None = None
    allocation: Allocation | None = None
    calls: Sequence[CallCost] = ()
    query: Query | None = None
    labelled_states: np.ndarray | None = None  # (Q, P) anchors: expert actions at single states
    timings: StageSeconds = field(default_factory=StageSeconds)
    sent: Sent = Sent()  # the evidence as it crossed the graph, for the round's bag

    @property
    def start(self) -> Start:
        return self.prescription.start


class AcquisitionMethod(ABC):
    name: str
    stop_reason: str | None = None  # why acquire() returned None

    @abstractmethod
    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        """Choose this round's demonstration, or None when no failure remains."""

    def state(self) -> np.ndarray:
        """What the method carries from one round to the next, as (n, w) rows, so a
        resumed run continues it (``restore``); most methods carry nothing."""
        return np.zeros((0, 0))

    def restore(self, rows: np.ndarray) -> None:
        if len(rows):
            raise ValueError(f"{self.name} carries no state between rounds; got {len(rows)} rows")


class ScreeningMethod(AcquisitionMethod):
    """A method that corrects one of the flagged failures of a round's screening pools
    (DISEIL, the controls): ``decide`` sees the failures of the first pool that has any."""

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        screened = screen_pools(ctx)
        if not screened.failures:
            self.stop_reason = no_failure_reason(ctx.rollouts_per_pool)
            return None
        t0 = time.perf_counter()
        acquisition = self.decide(ctx, screened)
        acquisition.timings = screened.seconds + StageSeconds(
            method_seconds=time.perf_counter() - t0)
        acquisition.sent = screened.sent | acquisition.sent
        return acquisition

    @abstractmethod
    def decide(self, ctx: RoundContext, screened: Screened) -> Acquisition:
        """This round's demonstration, from the round's flagged failures."""


def screen_pools(ctx: RoundContext) -> Screened:
    """Screen pools of fresh resets until one holds a failure, at most ``SCREENING_POOLS``;
    that pool's failures (none when none failed), with the seconds of every pool."""
    seconds = StageSeconds()
    for pool in range(SCREENING_POOLS):
        screened = ctx.stages.screen(ctx.round_index, pool,
                                     ctx.sample_resets(ctx.rollouts_per_pool), ctx.eta)
        seconds += screened.seconds
        if screened.failures:
            return Screened(screened.failures, seconds, screened.sent)
    return Screened([], seconds)
