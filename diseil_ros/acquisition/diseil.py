"""DISEIL: perceive, partition, prioritize, prescribe (Section 3, Algorithm 1).

The round's screening pool is ``rollouts_per_round`` fresh resets; the failed episodes
are flagged, described, clustered and prioritised, and the prescriber's proposal is
accepted only when the constraint store's checks pass and the current policy does not
already solve it.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from diseil_ros.acquisition.base import Acquisition, AcquisitionMethod, RoundContext
from diseil_ros.config import RunConfig
from diseil_ros.core.context import context_set
from diseil_ros.core.flagging import flag_step
from diseil_ros.core.partition import partition_failures
from diseil_ros.core.prescribe import (Candidate, Prescriber, PrescriptionRequest,
                                       RepresentativePrescriber, prescribe)
from diseil_ros.core.prioritize import ClusterMemory, largest_mode, select_target
from diseil_ros.core.types import Failure, Partition
from diseil_ros.runner.rollout import Episode, rollout_configs, run_policy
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


class Diseil(AcquisitionMethod):
    name = "diseil"

    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg
        self.memory = ClusterMemory(cfg.memory.weight, cfg.memory.recency, cfg.memory.bandwidth)
        self.prescriber = make_prescriber(cfg.prescribe.prescriber)

    def verifier(self, ctx: RoundContext):
        """eq:verify: V_K (the store's checks) and the solvability screen."""
        def verify(candidate: Candidate) -> tuple[str, str] | None:
            verdict = ctx.task.checker.check(candidate.config)
            if verdict is not None:
                return verdict
            if candidate.from_anchor:
                state = ctx.task.restore(candidate.anchor_state)
                episode = run_policy(ctx.task, ctx.policy, ctx.obs_kind, state,
                                     candidate.config[None, :])[0]
            else:
                episode = rollout_configs(ctx.task, ctx.policy, ctx.obs_kind,
                                          candidate.config[None, :])[0]
            if episode.success:
                where = f"from t*={candidate.anchor_step}" if candidate.from_anchor else "from this start"
                return ("solved", f"the current policy already solves this configuration {where}; "
                        "a demonstration there teaches nothing")
            return None
        return verify

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        configs = ctx.sample_resets(self.cfg.rollouts_per_round)
        episodes = rollout_configs(ctx.task, ctx.policy, ctx.obs_kind, configs)
        timings["rollout_seconds"] = time.perf_counter() - t0

        t1 = time.perf_counter()
        failures = perceive(ctx.task, episodes, ctx.eta, self.cfg.flag.run_length)
        if not failures:
            return None
        peaks = np.array([f.peak_loss for f in failures])
        partition = partition_failures(
            np.stack([f.descriptor for f in failures]), peaks,
            [f.root_cause for f in failures],
            min_to_cluster=self.cfg.partition.min_to_cluster, k_cap=self.cfg.partition.k_cap,
            fixed_k=self.cfg.partition.fixed_k)
        target = select_target(partition, self.memory, ctx.round_index)
        star = largest_mode(partition.modes)
        context = [failures[i] for i in context_set(target, partition.standardized, peaks,
                                                    self.cfg.prescribe.kappa)]
        request = PrescriptionRequest(
            ctx.round_index, target, context, failures, partition, ctx.task.config_length,
            bridging_allowed=ctx.task.store.metadata.bridging_applicable)
        prescription = prescribe(self.prescriber, request, self.verifier(ctx),
                                 self.cfg.prescribe.j_max)
        self.memory.add(target, ctx.round_index)
        timings["method_seconds"] = time.perf_counter() - t1

        record = self._record(failures, partition, target.index, star.index, context, prescription)
        return Acquisition(prescription.config, prescription.from_anchor,
                           prescription.anchor_state, record, timings)

    @staticmethod
    def _record(failures: list[Failure], partition: Partition, target_index: int,
                star_index: int, context: list[Failure], prescription) -> dict[str, Any]:
        target = partition.modes[target_index]
        return {
            "n_failures": len(failures),
            "n_crossed": int(sum(f.crossed for f in failures)),
            "k": partition.k,
            "clustered": partition.clustered,
            "silhouette": partition.silhouette,
            "mode_sizes": [m.size for m in partition.modes],
            "largest_mode_size": partition.modes[star_index].size,
            "target_mode_index": target_index,
            "target_mode_size": target.size,
            "target_mean_peak_loss": target.mean_peak_loss,
            "target_adjusted_severity": target.adjusted_severity,
            "context_episode_ids": [f.episode_id for f in context],
            "prescription_kind": prescription.kind.value,
            "prescriber": prescription.prescriber,
            "cited_episode_ids": list(prescription.cited),
            "start_config": [float(v) for v in prescription.config],
            "anchor_step": prescription.anchor_step if prescription.from_anchor else None,
            "confidence": prescription.confidence,
            "rejected": [
                {"attempt": r.attempt, "check": r.check, "reason": r.reason,
                 "kind": r.kind.value if r.kind else None, "cited": list(r.cited)}
                for r in prescription.rejected
            ],
        }
