"""Partition + prioritise + context set: the allocation stage of one round.

The in-process runner and the clusterer node both call this, so they make the same
decision from the same failures.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.core.context import ContextRule, context_set
from diseil_ros.core.partition import partition_failures
from diseil_ros.core.prioritize import ClusterMemory, largest_mode, select_target
from diseil_ros.core.types import Allocation, Failure

__all__ = ["Allocation", "allocate"]


def allocate(failures: list[Failure], memory: ClusterMemory, round_index: int, *,
             min_to_cluster: int = 4, k_cap: int = 6, fixed_k: int | None = None,
             kappa: int = 3, context_rule: ContextRule = "full", seed: int = 0) -> Allocation:
    """Cluster the failures, pick the target (eq:target), build S, and remember the target.

    ``seed`` only feeds the ``random`` context rule (A9's control), one draw per round.
    """
    if not failures:
        raise ValueError("allocation needs at least one failure")
    peaks = np.array([f.peak_loss for f in failures])
    partition = partition_failures(
        np.stack([f.descriptor for f in failures]), peaks, [f.root_cause for f in failures],
        min_to_cluster=min_to_cluster, k_cap=k_cap, fixed_k=fixed_k)
    target = select_target(partition, memory, round_index)
    rng = np.random.default_rng([seed, round_index]) if context_rule == "random" else None
    context = context_set(target, partition.standardized, peaks, kappa, context_rule, rng)
    memory.add(target, round_index)
    return Allocation(partition, target, largest_mode(partition.modes), context)
