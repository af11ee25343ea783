"""Batched policy rollouts that record what the failure monitor needs."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from diseil_ros.tasks.base import Task, TaskState

if TYPE_CHECKING:  # the policy module imports torch; rollouts themselves do not need it
    from diseil_ros.policies import Policy


@dataclass
class Episode:
    episode_id: int
    config: np.ndarray  # the configuration the episode was reset to
    actions: np.ndarray  # (T,) discrete or (T, A) continuous
    losses: np.ndarray  # (T,) per-step loss of the policy on the action it took
    anchors: np.ndarray  # (T, P) privileged state before each step
    success: bool
    final_state: np.ndarray | None = None  # (P,) privileged state after the last step

    @property
    def length(self) -> int:
        return len(self.actions)


def batch_actions(task: Task, batch: int, live: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The live episodes' actions in a full batch (finished episodes get zeros)."""
    acts = np.asarray(actions)
    if task.action_kind == "discrete":
        full = np.zeros(batch, np.int64)
    else:
        full = np.zeros((batch, task.action_dim), float)
    full[live] = acts
    return full


def run_policy(task: Task, policy: "Policy", obs_kind: str, state: TaskState,
               configs: np.ndarray, first_id: int = 0) -> list[Episode]:
    """Step every episode of ``state`` under the policy until all are done."""
    b = state.batch
    actions: list[list[np.ndarray]] = [[] for _ in range(b)]
    losses: list[list[float]] = [[] for _ in range(b)]
    anchors: list[list[np.ndarray]] = [[] for _ in range(b)]
    while not state.done.all():
        live = np.flatnonzero(~state.done)
        act, loss = policy.act(task.observe(state, obs_kind)[live])
        anchor = task.anchor(state)
        for j, i in enumerate(live):
            actions[i].append(act[j])
            losses[i].append(float(loss[j]))
            anchors[i].append(anchor[i])
        state = task.step(state, batch_actions(task, b, live, act))
    final = task.anchor(state)
    dtype = np.int64 if task.action_kind == "discrete" else float
    return [
        Episode(first_id + i, np.asarray(configs[i], float), np.asarray(actions[i], dtype),
                np.asarray(losses[i], float), np.stack(anchors[i]), bool(state.success[i]),
                final[i])
        for i in range(b)
    ]


def rollout_configs(task: Task, policy: "Policy", obs_kind: str, configs: np.ndarray,
                    first_id: int = 0) -> list[Episode]:
    return run_policy(task, policy, obs_kind, task.reset(configs), configs, first_id)


def run_to_outcome(task: Task, policy: "Policy", obs_kind: str, state: TaskState) -> np.ndarray:
    """Per-episode success (B,) of the policy from ``state``, its actions only: where only
    the outcome is read (held-out evaluation, the solvability screen) no per-step loss is
    computed, which on the diffusion policy is most of a step's network passes. The actions
    are those ``run_policy`` takes from the same state."""
    while not state.done.all():
        live = np.flatnonzero(~state.done)
        act = policy.predict(task.observe(state, obs_kind)[live])
        state = task.step(state, batch_actions(task, state.batch, live, act))
    return np.asarray(state.success, bool)


def success_rate(task: Task, policy: "Policy", obs_kind: str, configs: np.ndarray) -> float:
    """Held-out success over ``configs``."""
    return float(np.mean(run_to_outcome(task, policy, obs_kind, task.reset(configs))))
