"""Partition + prioritise + context set: the allocation stage of one round.

The in-process runner and the clusterer node both call this, so they make the same
decision from the same failures.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.core.context import ContextRule, context_set
from diseil_ros.core.partition import partition_failures
from diseil_ros.core.prioritize import (ClusterMemory, TargetRule, choose_target, largest_mode,
                                        target_reason)
from diseil_ros.core.types import Allocation, Failure

__all__ = ["Allocation", "allocate"]

TARGET_STREAM = 1  # the target draw's stream beside the random context rule's


def allocate(failures: list[Failure], memory: ClusterMemory, round_index: int, *,
             min_to_cluster: int = 4, k_cap: int = 6, fixed_k: int | None = None,
             kappa: int = 3, context_rule: ContextRule = "full",
             target_rule: TargetRule = "severity", seed: int = 0) -> Allocation:
    """Cluster the failures, pick the target (eq:target, or a drawn ``target_rule``), build
    S, and remember the target.

    ``seed`` feeds the drawn rules only: the target draw and the ``random`` context rule
    (A9's control), each from its own stream per round.
    """
    if not failures:
        raise ValueError("allocation needs at least one failure")
    peaks = np.array([f.peak_loss for f in failures])
    partition = partition_failures(
        np.stack([f.descriptor for f in failures]), peaks, [f.root_cause for f in failures],
        min_to_cluster=min_to_cluster, k_cap=k_cap, fixed_k=fixed_k)
    target = choose_target(partition, memory, round_index, target_rule,
                           np.random.default_rng([seed, round_index, TARGET_STREAM]))
    rng = np.random.default_rng([seed, round_index]) if context_rule == "random" else None
    context = context_set(target, partition.standardized, peaks, kappa, context_rule, rng)
    memory.add(target, round_index)
    return Allocation(partition, target, largest_mode(partition.modes), context,
                      target_reason(partition, target, target_rule))
