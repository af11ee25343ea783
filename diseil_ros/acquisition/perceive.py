"""Perceive (eq:flag, eq:desc) and the prescriber names: shared by the in-process method
and the failure_monitor / prescriber nodes, and free of torch and scikit-learn."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

from diseil_ros.config import RunConfig
from diseil_ros.core.flagging import flag_step
from diseil_ros.core.prescribe import Prescriber, RepresentativePrescriber
from diseil_ros.core.types import Failure
from diseil_ros.runner.rollout import Episode, rollout_configs
from diseil_ros.tasks.base import Task

if TYPE_CHECKING:
    from diseil_ros.acquisition.base import RoundContext
    from diseil_ros.reasoning.stack import ReasoningStack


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
            final_state=ep.final_state,
        ))
    return failures


def screen_for_failures(ctx: "RoundContext", cfg: RunConfig,
                        timings: dict[str, float]) -> list[Failure]:
    """Roll the policy out from pools of fresh resets until one holds a failure, at most
    ``SCREENING_POOLS`` pools; the failures of that pool, or [] when none failed. Adds the
    rollouts' and the flagging's seconds to ``timings``."""
    from diseil_ros.acquisition.base import SCREENING_POOLS

    timings.setdefault("rollout_seconds", 0.0)
    timings.setdefault("method_seconds", 0.0)
    for _ in range(SCREENING_POOLS):
        t0 = time.perf_counter()
        episodes = rollout_configs(ctx.task, ctx.policy, ctx.obs_kind,
                                   ctx.sample_resets(cfg.rollouts_per_round))
        t1 = time.perf_counter()
        failures = perceive(ctx.task, episodes, ctx.eta, cfg.flag.run_length)
        timings["rollout_seconds"] += t1 - t0
        timings["method_seconds"] += time.perf_counter() - t1
        if failures:
            return failures
    return []


def bridging_allowed(cfg: RunConfig, task: Task) -> bool:
    """BRIDGE is offered where the store allows it and the run has not switched it off (A7)."""
    return task.store.metadata.bridging_applicable and cfg.prescribe.bridging


def policy_acts_deterministically(task: Task) -> bool:
    """Whether the policy class ``policies.make_task_policy`` trains on ``task`` acts
    deterministically (its ``deterministic``), known without building it: the prescriber
    node never imports torch."""
    return task.action_kind != "continuous"


def store_checks_on(cfg: RunConfig) -> bool:
    """The store's symbolic checks run unless A6 removed the store from a model run."""
    return cfg.reasoning.use_constraints or not cfg.prescribe.uses_models


def make_prescriber(cfg: RunConfig, task: Task) -> tuple[Prescriber, "ReasoningStack | None"]:
    """The configured prescriber, and the reasoning stack behind it when it uses models."""
    if not cfg.prescribe.uses_models:
        if cfg.prescribe.prescriber != "representative":
            raise ValueError(f"unknown prescriber {cfg.prescribe.prescriber!r}")
        return RepresentativePrescriber(), None
    from diseil_ros.reasoning.stack import make_reasoning_prescriber

    return make_reasoning_prescriber(task, cfg.prescribe, cfg.reasoning)
