"""Perceive (eq:flag, eq:desc): a round's failed episodes flagged and described, shared by
the in-process stages and the failure_monitor node, and free of torch and scikit-learn."""
from __future__ import annotations

from diseil_ros.acquisition.rollout import Episode
from diseil_ros.core.flagging import flag_step
from diseil_ros.core.types import Failure
from diseil_ros.tasks.base import Task


def perceive(task: Task, episodes: list[Episode], eta: float, run_length: int) -> list[Failure]:
    """Flag each failed episode (eq:flag) and describe it at t* (eq:desc)."""
    failures = []
    for ep in episodes:
        if ep.success:
            continue
        flag = flag_step(ep.losses, eta, run_length)
        anchor = ep.anchors[flag.t_star]
        truth = task.failure_cause(ep.anchors, ep.actions, ep.final_state) \
            if ep.final_state is not None else None
        failures.append(Failure(
            episode_id=ep.episode_id, start_config=ep.config, loss_trace=ep.losses,
            t_star=flag.t_star, crossed=flag.crossed, anchor_state=anchor,
            descriptor=task.descriptor(anchor, flag.t_star, ep.length), episode_length=ep.length,
            final_state=ep.final_state, states=ep.anchors, actions=ep.actions,
            true_cause=truth[0] if truth else None, true_phase=truth[1] if truth else None,
        ))
    return failures
