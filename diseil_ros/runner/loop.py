"""Algorithm 1, once, over a backend (``runner.backend``): no ROS here.

fit on D0 -> while |D| - |D0| < B: the method chooses a start, the expert demonstrates
from it, goodness is measured on the policy of the round, D grows by one demonstration,
the policy is refitted from scratch and eta recalibrated, and the held-out set is
evaluated (so the success curve has B + 1 points). The loop stops early when a method
finds nothing to correct in a round, and says why.
"""
from __future__ import annotations

import copy
import hashlib
import platform
import subprocess
import time
from functools import cache
from pathlib import Path
from importlib.metadata import PackageNotFoundError, version
from typing import Any, Generic

import numpy as np

from diseil_ros.acquisition.base import Acquisition, AcquisitionMethod, RoundContext
from diseil_ros.acquisition.wiring import new_memory, policy_class_name
from diseil_ros.acquisition.registry import effective_config, make_method
from diseil_ros.config import RunConfig
from diseil_ros.core.budget import Budget
from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.prescribe import declined_seconds
from diseil_ros.core.prioritize import ClusterMemory
from diseil_ros.core.records import (Checkpoint, HeldOut, Fairness, RoundRecord, RoundTimings, RunStart,
                                     RunSummary, round_record, run_summary)
from diseil_ros.core.types import Start
from diseil_ros.runner.backend import Backend, DemoT, Resume, RoundLost, TeacherAbsent
from diseil_ros.runner.progress import PhaseClock, progress_bar
from diseil_ros.runner.seeds import SeedStreams


def fingerprint(configs: np.ndarray) -> str:
    """A short hash of a set of configurations, so runs can prove they shared it."""
    return hashlib.sha256(np.ascontiguousarray(configs, dtype=np.float64).tobytes()).hexdigest()[:16]


@cache
def source_commit() -> str:
    """The git commit the package's sources were at when this process first asked, "-dirty"
    when tracked files differed from it; "not a git checkout" for an installed copy. Asked
    once per process: a bench worker runs the code it loaded, whatever lands meanwhile."""
    checkout = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"], text=True,
                              capture_output=True, timeout=10, check=True).stdout.strip()
        changed = subprocess.run(["git", "-C", str(checkout), "status", "--porcelain",
                                  "--untracked-files=no", "--", "diseil_ros", "config", "msg",
                                  "srv"], text=True, capture_output=True, timeout=10,
                                 check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return head + ("-dirty" if changed else "")


def package_versions() -> dict[str, str]:
    """Versions as installed (from package metadata: a coordinator never imports torch), and
    the sources' commit (a table is of one commit, or says which)."""
    out = {"python": platform.python_version(), "numpy": np.__version__,
           "diseil_ros": source_commit()}
    for name in ("torch", "scikit-learn", "rosbags", "ros-jazzy-rclpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def needs_cameras(cfg: RunConfig) -> bool:
    """A simulator task renders for image observations and for the VLM's frames."""
    return cfg.obs == "image" or (cfg.prescribe.uses_models and cfg.reasoning.use_vlm)


def new_run_id(cfg: RunConfig) -> str:
    import uuid

    return (f"{cfg.task}-{cfg.obs}-{cfg.method}-s{cfg.seed}-"
            f"{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}")


def run_loop(cfg: RunConfig, backend: Backend[DemoT], run_id: str | None = None,
             progress: bool = False, resume: Resume[DemoT] | None = None) -> RunSummary:
    """Run Algorithm 1 for ``cfg.method`` over ``backend``; the run's summary. With
    ``resume`` (a run read back from its bags) it continues that run after its last
    finished round, as if it had never stopped."""
    wall0 = time.perf_counter()
    cfg = effective_config(cfg)
    task = backend.task
    if cfg.obs not in task.observation_kinds:
        raise ValueError(f"task {cfg.task} has no {cfg.obs!r} observations")
    excluded = task.reserved_layouts()  # held-out and validation, whatever the limit
    heldout = evaluation_starts(task, cfg)
    run: _Run[DemoT] = _Run(cfg, SeedStreams(cfg.seed), make_method(cfg), new_memory(cfg))
    bar = progress_bar(cfg, progress, 0 if resume is None else len(resume.rounds))
    run.phase = PhaseClock(bar)

    def sample_resets(n: int) -> np.ndarray:
        return task.sample_configs(run.streams.resets, n, exclude=excluded)

    if resume is None:
        start, initial, initial_shared, eta = _round_zero(cfg, backend, run, heldout, excluded,
                                                          run_id, wall0)
        rounds: list[RoundRecord] = []
        elapsed0 = 0.0
    else:
        start, rounds = resume.start, list(resume.rounds)
        initial, initial_shared = resume.initial_success_rate, resume.initial_shared_seconds
        eta = run.resume(backend, resume)
        elapsed0 = resume.elapsed_seconds

    budget = Budget(cfg.budget, cfg.budget_unit, [r.expert_steps for r in rounds],
                    [r.timings.teacher_spent for r in rounds])
    stopped_early: str | None = None
    if bar is not None:
        bar.n = budget.used
    while not budget.exhausted:
        round_index = len(rounds) + 1
        ctx = RoundContext(round_index, eta, run.streams.policy_seed(round_index - 1),
                           backend.stages, sample_resets, run.streams.method,
                           cfg.rollouts_per_round, run.memory, run.coverage)
        try:
            done = run.round(backend, ctx, budget, heldout)
        except TeacherAbsent as absent:
            run.method.stop_reason = f"the teacher did not demonstrate ({absent})"
            done = None
        if done is None:
            stopped_early = f"round {round_index}: {run.method.stop_reason}"
            backend.record_stop(round_index, budget.used, eta, stopped_early,
                                elapsed0 + time.perf_counter() - wall0)
            break
        record, acquisition, demo, heldout_after, eta_after = done
        spent = budget.spent
        budget.spend(demo.expert_steps, record.timings.teacher_spent)
        rounds.append(record)
        run.cover(backend, [demo])
        backend.record_round(record, acquisition, demo, heldout_after,
                             run.checkpoint(round_index, budget.used, eta_after),
                             elapsed0 + time.perf_counter() - wall0)
        eta = eta_after
        run.phase(f"round {round_index} done: held-out SR {record.success_rate:.3f}, "
                  f"{record.n_failures if record.n_failures is not None else '-'} failures")
        if bar is not None:
            bar.update(budget.spent - spent)
    if bar is not None:
        bar.close()
    return run_summary(start, rounds, initial, initial_shared,
                       elapsed0 + time.perf_counter() - wall0, stopped_early)


def _round_zero(cfg: RunConfig, backend: Backend[DemoT], run: _Run[DemoT], heldout: np.ndarray,
                excluded: set[tuple[float, ...]], run_id: str | None, wall0: float
                ) -> tuple[RunStart, float, float, float]:
    """D0, the first fit, the initial held-out evaluation; (start, initial success,
    its shared seconds, eta)."""
    task = backend.task
    d0_configs = task.sample_configs(run.streams.d0, cfg.d0_size, exclude=excluded)
    t0 = time.perf_counter()
    run.dataset = []
    for i, c in enumerate(d0_configs):
        run.phase(f"D0: the expert's demonstration {i + 1} of {len(d0_configs)}", "demonstration")
        run.dataset.append(backend.demonstrate(0, Start(np.asarray(c, float))))
    expert_seconds = time.perf_counter() - t0
    run.cover(backend, run.dataset)
    t_shared = time.perf_counter()
    run.phase(f"fitting the policy on D0 ({len(run.dataset)} demonstrations)", "fit")
    eta, fit_seconds = backend.fit(run.streams.policy_seed(0), run.dataset, new_dataset=True)
    run.phase(f"held-out evaluation ({len(heldout)} starts)", "heldout")
    initial = backend.evaluate(0, heldout)
    initial_shared = time.perf_counter() - t_shared
    start = RunStart(
        run_id=run_id or new_run_id(cfg), task=cfg.task, obs=cfg.obs, method=cfg.method,
        seed=cfg.seed, budget=cfg.budget, budget_unit=cfg.budget_unit, d0_size=cfg.d0_size,
        heldout_size=len(heldout),
        fairness=Fairness(d0_sha=fingerprint(d0_configs), heldout_sha=fingerprint(heldout),
                          expert=f"{cfg.task}:{type(task).__name__}.expert_actions",
                          policy=policy_class_name(task, cfg.obs)),
        config=cfg.model_dump(), versions=package_versions())
    backend.record_start(start, list(run.dataset), initial, expert_seconds, fit_seconds,
                         initial_shared, run.checkpoint(0, 0, eta), time.perf_counter() - wall0)
    return start, initial.success_rate, initial_shared, eta


class _Run(Generic[DemoT]):
    """What the loop carries from round to round: D, the seed streams, the cluster memory,
    the method's own state; a round that is lost (``RoundLost``) starts again from it."""

    def __init__(self, cfg: RunConfig, streams: SeedStreams, method: AcquisitionMethod,
                 memory: ClusterMemory) -> None:
        self.cfg, self.streams, self.method, self.memory = cfg, streams, method, memory
        self.dataset: list[DemoT] = []
        self.coverage = CoverageRecord()  # phi of every state D's demonstrations visited
        self.answered: dict[bytes, DemoT] = {}  # the expert's answers of a round run again
        self.phase: Any = PhaseClock(None)  # shows what the loop is doing (the progress bar)

    def cover(self, backend: Backend[DemoT], demos: list[DemoT]) -> None:
        """Add what ``demos`` demonstrate to the coverage record."""
        for demo in demos:
            states = backend.visited_states(demo)
            if states.size:
                self.coverage.add(backend.task.demonstrated_descriptors(states))

    def checkpoint(self, rounds_done: int, demonstrations_used: int, eta: float) -> Checkpoint:
        resets, method = self.streams.state()
        return Checkpoint(rounds_done=rounds_done, demonstrations_used=demonstrations_used,
                          eta=eta, resets_rng=copy.deepcopy(resets), method_rng=copy.deepcopy(method),
                          memory=list(self.memory.entries), method_state=self.method.state())

    def restore(self, c: Checkpoint) -> None:
        self.streams.restore(copy.deepcopy(c.resets_rng), copy.deepcopy(c.method_rng))
        self.memory.entries = list(c.memory)
        self.method.restore(c.method_state)

    def resume(self, backend: Backend[DemoT], resume: Resume[DemoT]) -> float:
        """Restore the state of ``resume``'s last finished round and refit its policy on D;
        eta (as the run recorded it)."""
        c = resume.checkpoint
        self.restore(c)
        self.dataset = list(resume.demos)
        self.coverage = CoverageRecord()
        self.cover(backend, self.dataset)
        eta, _ = backend.fit(self.streams.policy_seed(c.rounds_done), self.dataset,
                             new_dataset=True)
        if not np.isclose(eta, c.eta, rtol=1e-9, atol=1e-12):
            raise RuntimeError(
                f"resume: refitting the policy on D gives eta {eta!r}, the run recorded {c.eta!r}; "
                "the fit does not reproduce here (another torch build or thread count?), so "
                "the resumed run would not decide as the original")
        return c.eta

    def round(self, backend: Backend[DemoT], ctx: RoundContext, budget: Budget,
              heldout: np.ndarray) -> tuple[RoundRecord, Acquisition, DemoT, HeldOut, float] | None:
        """One round, run again from its start while the backend loses it to a node that
        died and was restarted; None when the method stops."""
        begin = self.checkpoint(ctx.round_index - 1, budget.used, ctx.eta)
        while True:
            try:
                return self._round(backend, ctx, heldout, budget.step_cap())
            except RoundLost:
                self.restore(begin)
                while True:  # the refit may be lost too, if a node dies again meanwhile
                    try:
                        backend.fit(ctx.fit_seed, self.dataset, new_dataset=True)
                        break
                    except RoundLost:
                        continue

    def _round(self, backend: Backend[DemoT], ctx: RoundContext, heldout: np.ndarray,
               step_cap: int | None
               ) -> tuple[RoundRecord, Acquisition, DemoT, HeldOut, float] | None:
        self.phase(f"round {ctx.round_index}: {self.cfg.method} screens and chooses a start",
                   "screening")
        acquisition = self.method.acquire(ctx)
        if acquisition is None:
            return None
        t_expert = time.perf_counter()
        self.phase(f"round {ctx.round_index}: the expert demonstrates", "demonstration")
        demo = self._demonstrate(backend, ctx.round_index, acquisition, step_cap)
        goodness = backend.goodness(demo)
        expert_seconds = time.perf_counter() - t_expert

        t_shared = time.perf_counter()
        self.phase(f"round {ctx.round_index}: refitting on {len(self.dataset) + 1} demonstrations",
                   "fit")
        eta_after, fit_seconds = backend.fit(self.streams.policy_seed(ctx.round_index), [demo])
        self.dataset.append(demo)
        try:
            self.phase(f"round {ctx.round_index}: held-out evaluation ({len(heldout)} starts)",
                       "heldout")
            outcome = backend.evaluate(ctx.round_index, heldout)
        except RoundLost:
            self.dataset.pop()
            raise
        shared = time.perf_counter() - t_shared
        timings = RoundTimings(shared_seconds=shared, fit_seconds=fit_seconds,
                               expert_seconds=expert_seconds,
                               rollout_seconds=acquisition.timings.rollout_seconds,
                               method_seconds=acquisition.timings.method_seconds,
                               teacher_seconds=(expert_seconds if demo.teacher_seconds is None
                                                else float(demo.teacher_seconds)),
                               decision_seconds=float(demo.decision_seconds),
                               declined_seconds=declined_seconds(acquisition.prescription))
        record = round_record(ctx.round_index, acquisition.prescription, eta=ctx.eta,
                              goodness=goodness, expert_steps=demo.expert_steps,
                              expert_success=demo.success, success_rate=outcome.success_rate,
                              timings=timings,
                              taught_by=demo.taught_by, failures=acquisition.failures,
                              allocation=acquisition.allocation, calls=acquisition.calls,
                              query=acquisition.query)
        self.answered.clear()
        return record, acquisition, demo, outcome, eta_after

    def _demonstrate(self, backend: Backend[DemoT], round_index: int,
                     acquisition: Acquisition, step_cap: int | None) -> DemoT:
        """The expert's answer, no longer than ``step_cap`` steps (a step budget's steps
        left: states to label beyond it are dropped); one already given in an attempt of
        this round that was lost is reused, so the expert is never asked twice for the
        same start."""
        states = acquisition.labelled_states
        if states is not None and step_cap is not None:
            states = states[:step_cap]
        if states is not None:
            key = b"states" + np.ascontiguousarray(states, float).tobytes()
        else:
            s = acquisition.start
            key = b"start" + b"|".join(np.ascontiguousarray(v, float).tobytes() for v in (
                s.config, s.anchor_state if s.anchor_state is not None else [], [s.anchor_step]))
        if key not in self.answered:
            self.answered[key] = (
                backend.label_states(round_index, states) if states is not None
                else backend.demonstrate(round_index, acquisition.start, step_cap))
        return self.answered[key]


def evaluation_starts(task: Any, cfg: RunConfig) -> np.ndarray:
    """The starts success is measured on (``evaluate_on``), the first ``heldout_limit``."""
    starts = task.validation_configs() if cfg.evaluate_on == "validation" \
        else task.heldout_configs()
    chosen: np.ndarray = starts[:cfg.heldout_limit]
    return chosen
