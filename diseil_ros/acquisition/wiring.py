"""The round's stages assembled from the run config: the prescriber, the allocation with
its settings, the cluster memory, the prescription request, the store's admission check
and the verifier. Shared by the in-process stages and the clusterer and prescriber nodes,
and free of torch (scikit-learn loads only inside ``allocate_round``)."""
from __future__ import annotations

from typing import TYPE_CHECKING
from collections.abc import Callable, Sequence

import numpy as np

from diseil_ros.config import RunConfig
from diseil_ros.core.bridge import CoveragePrescriber
from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.prescribe import (Candidate, Prescriber, PrescriptionRequest,
                                       RepresentativePrescriber, StoreCheck, Verifier,
                                       verify_candidate)
from diseil_ros.core.prioritize import ClusterMemory, MemoryEntry
from diseil_ros.core.types import Allocation, Failure
from diseil_ros.tasks.base import Task

if TYPE_CHECKING:
    from diseil_ros.reasoning.stack import ReasoningStack


def bridging_allowed(cfg: RunConfig, task: Task) -> bool:
    """BRIDGE is offered where the store allows it and the run has not switched it off (A7)."""
    return task.store.metadata.bridging_applicable and cfg.prescribe.bridging


def policy_acts_deterministically(task: Task) -> bool:
    """Whether the policy class ``policies.make_task_policy`` trains on ``task`` acts
    deterministically (its ``deterministic``), known without building it: the prescriber
    node never imports torch."""
    return task.action_kind != "continuous"


def policy_class_name(task: Task, obs_kind: str) -> str:
    """The class ``policies.make_task_policy`` builds for ``task`` and ``obs_kind``, named
    without building it (a coordinator never imports torch)."""
    if task.action_kind == "continuous":
        return "DiffusionPolicy"
    return {"state": "MLPPolicy", "image": "CNNPolicy"}[obs_kind]


def store_checks_on(cfg: RunConfig) -> bool:
    """The store's symbolic checks run unless A6 removed the store from a model run."""
    return cfg.reasoning.use_constraints or not cfg.prescribe.uses_models


def make_prescriber(cfg: RunConfig, task: Task) -> tuple[Prescriber, ReasoningStack | None]:
    """The configured prescriber, and the reasoning stack behind it when it uses models."""
    if cfg.prescribe.prescriber == "coverage" and not cfg.prescribe.uses_models:
        admits = admitted(cfg, task)
        return CoveragePrescriber(task.bridge_starts, task.start_descriptor,
                                  lambda config: admits(config) is None), None
    if not cfg.prescribe.uses_models:
        if cfg.prescribe.prescriber != "representative":
            raise ValueError(f"unknown prescriber {cfg.prescribe.prescriber!r}")
        return RepresentativePrescriber(), None
    if cfg.prescribe.prescriber == "coverage":
        raise ValueError("the coverage rule does not label failures; label_failures runs "
                         "with prescriber representative (A4) or language_model")
    from diseil_ros.reasoning.stack import make_reasoning_prescriber

    return make_reasoning_prescriber(task, cfg.prescribe, cfg.reasoning)


def allocate_round(cfg: RunConfig, failures: list[Failure], memory: ClusterMemory,
                   round_index: int) -> Allocation:
    """The allocation stage with the run's settings (the clusterer node and the in-process
    stages both call this)."""
    from diseil_ros.core.allocate import allocate  # scikit-learn: not for the other nodes

    p = cfg.partition
    return allocate(failures, memory, round_index, min_to_cluster=p.min_to_cluster,
                    k_cap=p.k_cap, fixed_k=p.fixed_k, kappa=cfg.prescribe.kappa,
                    context_rule=cfg.prescribe.context_rule,
                    target_rule=cfg.prescribe.target_rule, seed=cfg.seed)


def new_memory(cfg: RunConfig, entries: Sequence[MemoryEntry] = ()) -> ClusterMemory:
    """The run's cluster memory M with ``cfg``'s weights, holding ``entries`` (a resumed
    run's, or the coordinator's copy sent to a clusterer)."""
    m = cfg.memory
    return ClusterMemory(m.weight, m.recency, m.bandwidth, list(entries))


def prescription_request(cfg: RunConfig, task: Task, round_index: int, alloc: Allocation,
                         failures: list[Failure], coverage: CoverageRecord | None = None
                         ) -> PrescriptionRequest:
    """What the prescriber sees this round (a mode set that came over the graph is checked
    against its failures first: ``nodes.validate.mode_set``)."""
    return PrescriptionRequest(round_index, alloc.target, [failures[i] for i in alloc.context],
                               failures, alloc.partition, task.config_length,
                               bridging_allowed=bridging_allowed(cfg, task),
                               coverage=coverage or CoverageRecord(),
                               target_reason=alloc.target_reason)


def admitted(cfg: RunConfig, task: Task) -> StoreCheck:
    """V_K for a new start (the store's checks, unless A6 removed them), and whatever the
    store says, no start from the held-out or validation set: a demonstration there would
    leak the sets that measure the policy into its training data."""
    store_check = task.checker.check if store_checks_on(cfg) else None
    reserved: set[tuple[float, ...]] = set()

    def check(config: np.ndarray) -> tuple[str, str] | None:
        verdict = store_check(config) if store_check is not None else None
        if verdict is not None:
            return verdict
        if not reserved:
            reserved.update(task.reserved_layouts())
        if task.layout_key(config) in reserved:
            return ("reserved", "this layout belongs to the held-out or validation set, "
                    "which no demonstration may use")
        return None

    return check


def make_verifier(cfg: RunConfig, task: Task, solves: Callable[[Candidate], bool]) -> Verifier:
    """eq:verify with the run's store setting; ``solves`` is the solvability screen (a
    rollout of the round's policy here or through sim_bridge), raising Rejected when the
    simulator cannot build the start. A SELECT restores a recorded failure of a
    collection start, so only a new start is checked against the reserved sets."""
    store_check = task.checker.check if store_checks_on(cfg) else None
    new_start_check = admitted(cfg, task)
    deterministic = policy_acts_deterministically(task)
    return lambda candidate: verify_candidate(
        candidate, store_check if candidate.from_anchor else new_start_check, solves,
        deterministic)
