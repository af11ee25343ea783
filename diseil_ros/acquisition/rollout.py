"""Batched policy rollouts, on the one step loop (``tasks.base.drive``).

``run_policy`` records what the failure monitor needs (actions, per-step losses, the
privileged state before each step); ``run_to_outcome`` only the outcome; ``run_watched``
lets a ``RolloutWatch`` read every step where the policy lives (the gates, STAGGER).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from diseil_ros.acquisition.chunks import actor_for
from diseil_ros.tasks.base import Task, TaskState, drive

if TYPE_CHECKING:  # the policy module imports torch; rollouts themselves do not need it
    from diseil_ros.acquisition.base import WatchResult
    from diseil_ros.acquisition.watch import RolloutWatch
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


def run_policy(task: Task, policy: Policy, obs_kind: str, state: TaskState,
               configs: np.ndarray, first_id: int = 0) -> list[Episode]:
    """Step every episode of ``state`` under the policy until all are done."""
    b = state.batch
    actions: list[list[np.ndarray]] = [[] for _ in range(b)]
    losses: list[list[float]] = [[] for _ in range(b)]
    anchors: list[list[np.ndarray]] = [[] for _ in range(b)]
    actor = actor_for(policy)

    def learner(state: TaskState, live: np.ndarray) -> np.ndarray:
        act, loss = actor.step(task.observe(state, obs_kind)[live], list(live), state.t[live], True)
        assert loss is not None
        anchor = task.anchor(state)
        for j, i in enumerate(live):
            actions[i].append(act[j])
            losses[i].append(float(loss[j]))
            anchors[i].append(anchor[i])
        return act

    state = drive(task, state, learner)
    final = task.anchor(state)
    dtype = np.int64 if task.action_kind == "discrete" else float
    return [
        Episode(first_id + i, np.asarray(configs[i], float), np.asarray(actions[i], dtype),
                np.asarray(losses[i], float), np.stack(anchors[i]), bool(state.success[i]),
                final[i])
        for i in range(b)
    ]


def rollout_configs(task: Task, policy: Policy, obs_kind: str, configs: np.ndarray,
                    first_id: int = 0) -> list[Episode]:
    return run_policy(task, policy, obs_kind, task.reset(configs), configs, first_id)


def run_to_outcome(task: Task, policy: Policy, obs_kind: str, state: TaskState) -> np.ndarray:
    """Per-episode success (B,) of the policy from ``state``, its actions only: where only
    the outcome is read (held-out evaluation, the solvability screen) no per-step loss is
    computed, which on the diffusion policy is most of a step's network passes. The actions
    are those ``run_policy`` takes from the same state."""
    actor = actor_for(policy)
    state = drive(task, state, lambda s, live: actor.step(task.observe(s, obs_kind)[live],
                                                          list(live), s.t[live], False)[0])
    return np.asarray(state.success, bool)


def success_rate(task: Task, policy: Policy, obs_kind: str, configs: np.ndarray) -> float:
    """Held-out success over ``configs``."""
    return float(np.mean(run_to_outcome(task, policy, obs_kind, task.reset(configs))))


def run_watched(task: Task, policy: Policy, obs_kind: str, configs: np.ndarray,
                watch: RolloutWatch) -> WatchResult:
    """Roll the policy out from ``configs`` with ``watch`` reading every step (its
    episodes are the pool indices); what the watch found."""
    state = task.reset(configs)
    watch.begin(state.batch)
    actor = actor_for(policy)

    def learner(state: TaskState, live: np.ndarray) -> np.ndarray:
        obs = task.observe(state, obs_kind)[live]
        acts, losses = actor.step(obs, list(live), state.t[live], True)
        assert losses is not None
        watch.step(live, state.t[live], obs, acts, losses, task.anchor(state)[live])
        return acts

    state = drive(task, state, learner)
    return watch.end(np.asarray(state.success, bool))
