"""DISEIL: perceive, partition, prioritize, prescribe (Section 3, Algorithm 1).

The round's screening pool is ``rollouts_per_round`` fresh resets; the failed episodes
are flagged, described, clustered and prioritised, and the prescriber's proposal is
accepted only when the constraint store's checks pass and the current policy does not
already solve it.
"""
from __future__ import annotations

import time
from typing import Any


from diseil_ros.acquisition.base import (Acquisition, AcquisitionMethod, RoundContext,
                                          no_failure_reason)
from diseil_ros.acquisition.perceive import (bridging_allowed, make_prescriber,
                                             screen_for_failures, store_checks_on)
from diseil_ros.config import RunConfig
from diseil_ros.core.allocate import Allocation, allocate
from diseil_ros.core.prescribe import (Candidate, Prescriber, Prescription, PrescriptionRequest,
                                       Verifier, prescribe, verify_candidate)
from diseil_ros.core.prioritize import ClusterMemory
from diseil_ros.core.types import Failure
from diseil_ros.reasoning.client import CallRecord
from diseil_ros.reasoning.stack import ReasoningStack, reasoning_summary
from diseil_ros.runner.rollout import run_to_outcome
from diseil_ros.tasks.base import InvalidConfiguration


class Diseil(AcquisitionMethod):
    name = "diseil"

    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg
        self.memory = ClusterMemory(cfg.memory.weight, cfg.memory.recency, cfg.memory.bandwidth)
        self.prescriber: Prescriber | None = None
        self.stack: ReasoningStack | None = None

    def verifier(self, ctx: RoundContext) -> Verifier:
        """eq:verify with the round's policy rolled out in this process."""
        store_check = ctx.task.checker.check if store_checks_on(self.cfg) else None

        def solves(candidate: Candidate) -> bool:
            state = (ctx.task.restore(candidate.anchor_state) if candidate.from_anchor
                     else ctx.task.reset(candidate.config[None, :]))
            return bool(run_to_outcome(ctx.task, ctx.policy, ctx.obs_kind, state)[0])

        return lambda candidate: verify_candidate(candidate, store_check, solves,
                                                  InvalidConfiguration,
                                                  # a policy that does not say is screened
                                                  getattr(ctx.policy, "deterministic", False))

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        timings: dict[str, float] = {}
        failures = screen_for_failures(ctx, self.cfg, timings)
        if not failures:
            self.stop_reason = no_failure_reason(self.cfg.rollouts_per_round)
            return None
        t1 = time.perf_counter()
        alloc = allocate(failures, self.memory, ctx.round_index,
                         min_to_cluster=self.cfg.partition.min_to_cluster,
                         k_cap=self.cfg.partition.k_cap, fixed_k=self.cfg.partition.fixed_k,
                         kappa=self.cfg.prescribe.kappa,
                         context_rule=self.cfg.prescribe.context_rule, seed=self.cfg.seed)
        context = [failures[i] for i in alloc.context]
        request = PrescriptionRequest(
            ctx.round_index, alloc.target, context, failures, alloc.partition,
            ctx.task.config_length, bridging_allowed=bridging_allowed(self.cfg, ctx.task))
        if self.prescriber is None:
            self.prescriber, self.stack = make_prescriber(self.cfg, ctx.task)
        if self.stack is not None:
            self.stack.begin_round(ctx.round_index)
        prescription = prescribe(self.prescriber, request, self.verifier(ctx),
                                 self.cfg.prescribe.j_max)
        timings["method_seconds"] += time.perf_counter() - t1

        calls = list(self.stack.transcript) if self.stack is not None else []
        record = round_record(failures, alloc, context, prescription, calls)
        return Acquisition(prescription.config, prescription.from_anchor,
                           prescription.anchor_state, record, timings)


def round_record(failures: list[Failure], alloc: Allocation, context: list[Failure],
                 prescription: Prescription, calls: list[CallRecord] = ()) -> dict[str, Any]:
    """The summary fields of one DISEIL round (the bag replay rebuilds the same dict)."""
    partition, target = alloc.partition, alloc.target
    return {
        "n_failures": len(failures),
        "n_crossed": int(sum(f.crossed for f in failures)),
        "k": partition.k,
        "clustered": partition.clustered,
        "silhouette": partition.silhouette,
        "mode_sizes": [m.size for m in partition.modes],
        "largest_mode_size": alloc.largest.size,
        "target_mode_index": target.index,
        "target_mode_size": target.size,
        "target_mean_peak_loss": target.mean_peak_loss,
        "target_adjusted_severity": target.adjusted_severity,
        "target_mode_label": target.label,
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
        "reasoning": reasoning_summary(list(calls)),
    }
