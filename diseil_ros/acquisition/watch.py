"""Watches: what a method reads at every step of a rollout, where the policy lives.

A query gate (Appendix C) reads a scalar signal at every step and marks the first step of
each episode where it fires; STAGGER scores every visited state by the learner's
uncertainty. Both need the policy (and a gate its own models, fitted on D each round), so
they run beside it: in this process for an in-process run, inside the policy node for a
graph run. The step loop is ``acquisition.rollout.run_watched`` in process and the policy
node's stream handler in the graph; both call ``begin``, ``step`` and ``end`` alike.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from diseil_ros.acquisition.base import WatchResult
from diseil_ros.acquisition.dataset import Dataset
from diseil_ros.config import RunConfig
from diseil_ros.tasks.base import Task

if TYPE_CHECKING:
    from diseil_ros.policies import Policy


@dataclass
class PolicySide:
    """What a watch is prepared from: the round's policy, D, and the fit's seed."""

    task: Task
    policy: Policy
    obs_kind: str
    dataset: Dataset
    fit_seed: int


class RolloutWatch(ABC):
    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg

    def prepare_round(self, side: PolicySide) -> None:
        """What a backend calls once per round: remember the round's policy side, prepare."""
        self.side = side
        self.prepare(side)

    @abstractmethod
    def prepare(self, side: PolicySide) -> None:
        """Once per round, before its watched rollouts: fit and calibrate on D."""

    @abstractmethod
    def begin(self, batch: int) -> None:
        """A watched rollout of ``batch`` episodes starts (episodes are pool indices)."""

    @abstractmethod
    def step(self, episodes: np.ndarray, t: np.ndarray, observations: np.ndarray,
             actions: np.ndarray, losses: np.ndarray, anchors: np.ndarray) -> None:
        """One step of the live ``episodes`` (B,): their step index, observations, the
        learner's actions and per-step losses, and the privileged states before the step."""

    @abstractmethod
    def end(self, success: np.ndarray) -> WatchResult:
        """The rollout ended with these outcomes (B,); what the watch found in it."""


class GateWatch(RolloutWatch):
    """The query-gated DAgger family on one skeleton: the first episode (in reset order, as
    a sequential DAgger run would meet them) whose gate fires is queried at that state."""

    name: str

    @abstractmethod
    def prepare(self, side: PolicySide) -> None:
        """Fit the gate's models on D and calibrate its thresholds (once per round)."""

    @abstractmethod
    def gate(self, side: PolicySide, observations: np.ndarray, actions: np.ndarray,
             losses: np.ndarray, episodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(fires (B,) bool, signal (B,) float) for the learner's actions at B states, given
        the policy's per-step loss of those actions and which episodes (pool indices) the B
        states belong to (a gate with a patience window keeps per-episode history)."""

    def start_pool(self, batch: int) -> None:
        """Hook called before each pool's rollout (per-episode gate state resets here)."""

    def observe_pool(self, side: PolicySide, observations: list[list[np.ndarray]],
                     actions: list[list[np.ndarray]], success: np.ndarray) -> None:
        """Hook for gates that learn from the states the learner visits (ThriftyDAgger)."""

    def begin(self, batch: int) -> None:
        self.first: dict[int, tuple[int, np.ndarray, float]] = {}
        self.seen: list[list[np.ndarray]] = [[] for _ in range(batch)]
        self.taken: list[list[np.ndarray]] = [[] for _ in range(batch)]
        self.start_pool(batch)

    def step(self, episodes, t, observations, actions, losses, anchors) -> None:
        fires, signal = self.gate(self.side, observations, actions, losses, episodes)
        for j, i in enumerate(int(e) for e in episodes):
            self.seen[i].append(observations[j])
            self.taken[i].append(actions[j])
            if fires[j] and i not in self.first:
                self.first[i] = (int(t[j]), np.asarray(anchors[j], float), float(signal[j]))

    def end(self, success: np.ndarray) -> WatchResult:
        self.observe_pool(self.side, self.seen, self.taken, np.asarray(success, bool).copy())
        if not self.first:
            return WatchResult(False, n_failed=int((~np.asarray(success, bool)).sum()))
        episode = min(self.first)
        step, anchor, signal = self.first[episode]
        failed = ~np.asarray(success, bool)
        return WatchResult(True, episode, step, signal, len(self.first), int(failed.sum()),
                           anchor[None, :], bool(failed[episode]))
