"""Algorithm 1, once, over a backend (``runner.backend``): no ROS here.

fit on D0 -> while |D| - |D0| < B: the method chooses a start, the expert demonstrates
from it, goodness is measured on the policy of the round, D grows by one demonstration,
the policy is refitted from scratch and eta recalibrated, and the held-out set is
evaluated (so the success curve has B + 1 points). The loop stops early when a method
finds nothing to correct in a round, and says why.
"""
from __future__ import annotations

import hashlib
import platform
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.perceive import policy_class_name
from diseil_ros.acquisition.registry import effective_config, make_method
from diseil_ros.config import RunConfig
from diseil_ros.core.budget import DemonstrationBudget
from diseil_ros.core.records import (Fairness, RoundRecord, RoundTimings, RunStart, RunSummary,
                                     round_record, run_summary)
from diseil_ros.core.types import Start
from diseil_ros.runner.backend import Backend
from diseil_ros.runner.seeds import SeedStreams


def fingerprint(configs: np.ndarray) -> str:
    """A short hash of a set of configurations, so runs can prove they shared it."""
    return hashlib.sha256(np.ascontiguousarray(configs, dtype=np.float64).tobytes()).hexdigest()[:16]


def package_versions() -> dict[str, str]:
    """Versions as installed (from package metadata: a coordinator never imports torch)."""
    out = {"python": platform.python_version(), "numpy": np.__version__}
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


def run_loop(cfg: RunConfig, backend: Backend[Any], run_id: str | None = None,
             progress: bool = False) -> RunSummary:
    """Run Algorithm 1 for ``cfg.method`` over ``backend``; the run's summary."""
    wall0 = time.perf_counter()
    cfg = effective_config(cfg)
    task = backend.task
    if cfg.obs not in task.observation_kinds:
        raise ValueError(f"task {cfg.task} has no {cfg.obs!r} observations")
    excluded = {tuple(c) for c in task.heldout_configs()}  # all of them, whatever the limit
    heldout = task.heldout_configs()[:cfg.heldout_limit]
    streams = SeedStreams(cfg.seed)
    method = make_method(cfg)

    def sample_resets(n: int) -> np.ndarray:
        return task.sample_configs(streams.resets, n, exclude=excluded)

    # round 0: D0, the first fit, the initial held-out evaluation
    d0_configs = task.sample_configs(streams.d0, cfg.d0_size, exclude=excluded)
    t0 = time.perf_counter()
    d0 = [backend.demonstrate(0, Start(np.asarray(c, float))) for c in d0_configs]
    expert_seconds = time.perf_counter() - t0
    t_shared = time.perf_counter()
    eta, fit_seconds = backend.fit(streams.policy_seed(0), d0, new_dataset=True)
    initial = backend.evaluate(0, heldout)
    initial_shared = time.perf_counter() - t_shared
    start = RunStart(
        run_id=run_id or new_run_id(cfg), task=cfg.task, obs=cfg.obs, method=cfg.method,
        seed=cfg.seed, budget=cfg.budget, d0_size=cfg.d0_size, heldout_size=len(heldout),
        fairness=Fairness(d0_sha=fingerprint(d0_configs), heldout_sha=fingerprint(heldout),
                          expert=f"{cfg.task}:{type(task).__name__}.expert_actions",
                          policy=policy_class_name(task, cfg.obs)),
        config=cfg.model_dump(), versions=package_versions())
    backend.record_start(start, d0, expert_seconds, fit_seconds, initial_shared, eta,
                         time.perf_counter() - wall0)

    budget = DemonstrationBudget(cfg.budget)
    rounds: list[RoundRecord] = []
    stopped_early: str | None = None
    bar = _progress(cfg, progress)
    round_index = 0
    while not budget.exhausted:
        round_index += 1
        ctx = RoundContext(round_index, eta, streams.policy_seed(round_index - 1),
                           backend.stages, sample_resets, streams.method, cfg.rollouts_per_round)
        acquisition = method.acquire(ctx)
        if acquisition is None:
            stopped_early = f"round {round_index}: {method.stop_reason}"
            backend.record_stop(round_index, budget.used, eta, stopped_early,
                                time.perf_counter() - wall0)
            break
        t_expert = time.perf_counter()
        if acquisition.labelled_states is not None:
            demo = backend.label_states(round_index, acquisition.labelled_states)
        else:
            demo = backend.demonstrate(round_index, acquisition.start)
        goodness = backend.goodness(demo)
        budget.spend(demo.expert_steps)
        expert_seconds = time.perf_counter() - t_expert

        t_shared = time.perf_counter()
        eta_after, fit_seconds = backend.fit(streams.policy_seed(round_index), [demo])
        success = backend.evaluate(round_index, heldout)
        shared = time.perf_counter() - t_shared
        timings = RoundTimings(shared_seconds=shared, fit_seconds=fit_seconds,
                               expert_seconds=expert_seconds,
                               rollout_seconds=acquisition.timings.get("rollout_seconds", 0.0),
                               method_seconds=acquisition.timings.get("method_seconds", 0.0))
        record = round_record(round_index, acquisition.prescription, eta=eta, goodness=goodness,
                              expert_steps=demo.expert_steps, expert_success=demo.success,
                              success_rate=success, timings=timings,
                              failures=acquisition.failures, allocation=acquisition.allocation,
                              calls=acquisition.calls, query=acquisition.query)
        rounds.append(record)
        backend.record_round(record, acquisition, demo, eta_after, budget.used,
                             time.perf_counter() - wall0)
        eta = eta_after
        if bar is not None:
            bar.set_postfix(sr=f"{success:.3f}", failures=record.n_failures)
            bar.update(1)
    if bar is not None:
        bar.close()
    return run_summary(start, rounds, initial, initial_shared, time.perf_counter() - wall0,
                       stopped_early)


def run_in_process(cfg: RunConfig, progress: bool = True) -> dict[str, Any]:
    """Algorithm 1 in this process (no ROS); the summary as JSON data."""
    from diseil_ros.runner.in_process import InProcess

    return run_loop(cfg, InProcess(effective_config(cfg)), progress=progress).model_dump(mode="json")


def _progress(cfg: RunConfig, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=cfg.budget, desc=f"{cfg.task}/{cfg.obs}/{cfg.method} seed {cfg.seed}",
                unit="demo", file=sys.stderr, leave=False)
