"""Perceive (eq:flag, eq:desc) and the prescriber names: shared by the in-process method
and the failure_monitor / prescriber nodes, and free of torch and scikit-learn."""
from __future__ import annotations

from diseil_ros.core.flagging import flag_step
from diseil_ros.core.prescribe import Prescriber, RepresentativePrescriber
from diseil_ros.core.types import Failure
from diseil_ros.runner.rollout import Episode
from diseil_ros.tasks.base import Task


def perceive(task: Task, episodes: list[Episode], eta: float, run_length: int) -> list[Failure]:
    """Flag each failed episode (eq:flag) and describe it at t* (eq:desc)."""
    failures = []
    for ep in episodes:
        if ep.success:
            continue
        flag = flag_step(ep.losses, eta, run_length)
        anchor = ep.anchors[flag.t_star]
        failures.append(Failure(
            episode_id=ep.episode_id, start_config=ep.config, loss_trace=ep.losses,
            t_star=flag.t_star, crossed=flag.crossed, anchor_state=anchor,
            descriptor=task.descriptor(anchor, flag.t_star, ep.length), episode_length=ep.length,
        ))
    return failures


def make_prescriber(name: str) -> Prescriber:
    if name == "representative":
        return RepresentativePrescriber()
    raise ValueError(f"unknown prescriber {name!r}")
