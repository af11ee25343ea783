"""D, the demonstrations a policy is trained on, and the refit that recalibrates eta."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING
from collections.abc import Callable

import numpy as np

from diseil_ros.core.flagging import calibrate_threshold
from diseil_ros.tasks.base import ExpertTrajectory, Task

if TYPE_CHECKING:
    from diseil_ros.policies import Policy


@dataclass
class Dataset:
    """D: demonstrations as (observations, actions) pairs, concatenated on demand, with the
    privileged states (T, P) each demonstration kept ((0, 0) where its source did not)."""

    observations: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)

    def add(self, trajectory: ExpertTrajectory) -> None:
        self.observations.append(trajectory.observations)
        self.actions.append(trajectory.actions)
        self.states.append(trajectory.states)

    def states_of(self, i: int) -> np.ndarray | None:
        """Demonstration ``i``'s privileged states, one per action, or None if not kept."""
        states = self.states[i] if i < len(self.states) else None
        return states if states is not None and len(states) == len(self.actions[i]) else None

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def samples(self) -> int:
        return int(sum(len(a) for a in self.actions))

    def arrays(self, targets: Callable[[np.ndarray], np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """(observations, actions), or with ``targets`` what each trajectory's actions
        train the policy on (a diffusion policy's chunks never cross a trajectory)."""
        acts = self.actions if targets is None else [targets(a) for a in self.actions]
        return np.concatenate(self.observations), np.concatenate(acts)


def collect_demonstrations(task: Task, obs_kind: str, configs: np.ndarray) -> Dataset:
    data = Dataset()
    for config in configs:
        data.add(task.expert_demonstration(task.reset(config), obs_kind))
    return data


def fit_policy(policy: Policy, data: Dataset, seed: int, quantile: float) -> tuple[float, float]:
    """Refit from scratch; return (eta, seconds)."""
    obs, acts = data.arrays(policy.targets)
    report = policy.fit(obs, acts, seed)
    return calibrate_threshold(report.training_losses, quantile), report.seconds
