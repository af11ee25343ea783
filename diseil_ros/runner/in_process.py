"""The in-process backend: the task, the policy and D in this process, every stage a call
into the library (``runner.backend``)."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from diseil_ros.acquisition.base import (Acquisition, Allocated, Prescribed, Screened,
                                         StageSeconds, Stages, WatchResult)
from diseil_ros.acquisition.dataset import Dataset, fit_policy
from diseil_ros.acquisition.perceive import perceive
from diseil_ros.acquisition.wiring import (allocate_round, make_prescriber, make_verifier,
                                           prescription_request)
from diseil_ros.acquisition.registry import effective_config, make_watch
from diseil_ros.acquisition.rollout import rollout_configs, run_to_outcome, run_watched
from diseil_ros.acquisition.watch import PolicySide
from diseil_ros.config import RunConfig
from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.prescribe import Candidate, Prescriber, Rejected, prescribe
from diseil_ros.core.prioritize import ClusterMemory
from diseil_ros.core.records import Checkpoint, HeldOut, RoundRecord, RunStart, RunSummary
from diseil_ros.core.types import Start
from diseil_ros.policies import make_task_policy
from diseil_ros.runner.loop import needs_cameras, run_loop
from diseil_ros.tasks import InvalidConfiguration, make_task
from diseil_ros.tasks.base import ExpertTrajectory

if TYPE_CHECKING:
    from diseil_ros.reasoning.stack import ReasoningStack




class InProcess:
    """Backend and Stages in one object; nothing is recorded beyond the summary."""

    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg
        self.task = make_task(cfg.task, cameras=needs_cameras(cfg))
        if cfg.obs not in self.task.observation_kinds:
            raise ValueError(f"task {cfg.task} has no {cfg.obs!r} observations")
        self.obs_kind = cfg.obs
        self.policy = make_task_policy(self.task, cfg.obs, cfg)
        self.data = Dataset()
        self.prescriber: Prescriber | None = None
        self.stack: ReasoningStack | None = None
        self.watch = make_watch(cfg)
        if self.watch is None:  # screening methods partition: load scikit-learn now, not
            import diseil_ros.core.allocate  # noqa: F401  inside round 1's method seconds
        self.stages: Stages = self

    # the backend ------------------------------------------------------------------------
    def demonstrate(self, round_index: int, start: Start,
                    max_steps: int | None = None) -> ExpertTrajectory:
        return self.task.expert_demonstration(self.task.begin(start), self.obs_kind, max_steps)

    def label_states(self, round_index: int, states: np.ndarray) -> ExpertTrajectory:
        return self.task.expert_labels(self.task.restore(states), self.obs_kind)

    def visited_states(self, demo: ExpertTrajectory) -> np.ndarray:
        return demo.states

    def goodness(self, demo: ExpertTrajectory) -> float:
        return float(np.mean(self.step_losses(demo)))

    def step_losses(self, demo: ExpertTrajectory) -> np.ndarray:
        """(T,) the current policy's per-step loss on ``demo``, in the policy's precision
        (goodness is its mean, taken in that precision as the policy node takes it)."""
        return np.asarray(self.policy.loss(demo.observations, self.policy.targets(demo.actions)))

    def fit(self, seed: int, demos: list[ExpertTrajectory],
            new_dataset: bool = False) -> tuple[float, float]:
        if new_dataset:
            self.data = Dataset()
        for demo in demos:
            self.data.add(demo)
        return fit_policy(self.policy, self.data, seed, self.cfg.flag.eta_quantile)

    def evaluate(self, round_index: int, configs: np.ndarray) -> HeldOut:
        return HeldOut(tuple(bool(s) for s in run_to_outcome(
            self.task, self.policy, self.obs_kind, self.task.reset(configs))))

    def record_start(self, start: RunStart, d0: list[ExpertTrajectory], heldout: HeldOut,
                     expert_seconds: float, fit_seconds: float, shared_seconds: float,
                     checkpoint: Checkpoint, elapsed: float) -> None:
        pass

    def record_round(self, record: RoundRecord, acquisition: Acquisition, demo: ExpertTrajectory,
                     heldout: HeldOut, checkpoint: Checkpoint, elapsed: float) -> None:
        pass

    def record_stop(self, round_index: int, demonstrations_used: int, eta: float,
                    reason: str, elapsed: float) -> None:
        pass

    # the stages -------------------------------------------------------------------------
    def screen(self, round_index: int, pool: int, configs: np.ndarray, eta: float) -> Screened:
        t0 = time.perf_counter()
        episodes = rollout_configs(self.task, self.policy, self.obs_kind, configs)
        t1 = time.perf_counter()
        failures = perceive(self.task, episodes, eta, self.cfg.flag.run_length)
        return Screened(failures, StageSeconds(t1 - t0, time.perf_counter() - t1))

    def allocate(self, round_index: int, screened: Screened,
                 memory: ClusterMemory) -> Allocated:
        return Allocated(allocate_round(self.cfg, screened.failures, memory, round_index))

    def _solves(self, candidate: Candidate) -> bool:
        try:
            state = self.task.begin(candidate.start)
        except InvalidConfiguration as err:
            raise Rejected("simulator", f"the simulator refused this configuration: {err}") from None
        return bool(run_to_outcome(self.task, self.policy, self.obs_kind, state)[0])

    def prescribe(self, round_index: int, allocated: Allocated, screened: Screened,
                  coverage: CoverageRecord) -> Prescribed:
        if self.prescriber is None:
            self.prescriber, self.stack = make_prescriber(self.cfg, self.task)
        if self.stack is not None:
            self.stack.begin_round(round_index)
        request = prescription_request(self.cfg, self.task, round_index, allocated.allocation,
                                       screened.failures, coverage)
        result = prescribe(self.prescriber, request, make_verifier(self.cfg, self.task, self._solves),
                           self.cfg.prescribe.j_max)
        return Prescribed(result, list(self.stack.transcript) if self.stack is not None else [])

    def prepare_watch(self, round_index: int, fit_seed: int) -> None:
        if self.watch is None:
            raise ValueError(f"{self.cfg.method} reads no watch")
        self.watch.prepare_round(PolicySide(self.task, self.policy, self.obs_kind, self.data,
                                            fit_seed))

    def watched_rollout(self, round_index: int, pool: int, configs: np.ndarray) -> WatchResult:
        if self.watch is None:
            raise ValueError(f"{self.cfg.method} reads no watch")
        return run_watched(self.task, self.policy, self.obs_kind, configs, self.watch)


def run_in_process(cfg: RunConfig, progress: bool = True) -> RunSummary:
    """Algorithm 1 in this process (no ROS), nothing recorded; the run's summary."""
    return run_loop(cfg, InProcess(effective_config(cfg)), progress=progress)
