"""Algorithm 1, in one process.

fit on D0 -> while |D| - |D0| < B: the method chooses a start, the expert demonstrates
from it, goodness is measured on the policy of the round, D grows by one demonstration,
the policy is refitted from scratch and eta recalibrated, and the held-out set is
evaluated (so the success curve has B + 1 points). The loop stops early when a round
has no failure.
"""
from __future__ import annotations

import platform
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from diseil_ros.acquisition import RoundContext, make_method
from diseil_ros.config import RunConfig
from diseil_ros.core.budget import DemonstrationBudget
from diseil_ros.core.flagging import calibrate_threshold
from diseil_ros.policies import Policy, make_task_policy
from diseil_ros.runner.rollout import success_rate
from diseil_ros.runner.seeds import SeedStreams
from diseil_ros.tasks import Task, make_task
from diseil_ros.tasks.base import ExpertTrajectory


@dataclass
class Dataset:
    """D: demonstrations as (observations, actions) pairs, concatenated on demand."""

    observations: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)

    def add(self, trajectory: ExpertTrajectory) -> None:
        self.observations.append(trajectory.observations)
        self.actions.append(trajectory.actions)

    def __len__(self) -> int:
        return len(self.actions)

    def arrays(self, targets: Callable[[np.ndarray], np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """(observations, actions), or with ``targets`` what each trajectory's actions
        train the policy on (a diffusion policy's chunks never cross a trajectory)."""
        acts = self.actions if targets is None else [targets(a) for a in self.actions]
        return np.concatenate(self.observations), np.concatenate(acts)


def fingerprint(configs: np.ndarray) -> str:
    """A short hash of a set of configurations, so runs can prove they shared it."""
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(configs, dtype=np.float64).tobytes()).hexdigest()[:16]


def collect_demonstrations(task: Task, obs_kind: str, configs: np.ndarray) -> Dataset:
    data = Dataset()
    for config in configs:
        data.add(task.expert_demonstration(task.reset(config), obs_kind))
    return data


def fit_policy(policy: Policy, data: Dataset, seed: int, quantile: float) -> tuple[float, float]:
    """Refit from scratch; return (eta, seconds)."""
    obs, acts = data.arrays(policy.targets)
    report = policy.fit(obs, acts, seed)
    return calibrate_threshold(report.training_losses, quantile), report.seconds


def needs_cameras(cfg: RunConfig) -> bool:
    """A simulator task renders for image observations and for the VLM's frames."""
    return cfg.obs == "image" or (cfg.prescribe.uses_models and cfg.reasoning.use_vlm)


def run_in_process(cfg: RunConfig, progress: bool = True) -> dict[str, Any]:
    """Run Algorithm 1 and return the run summary."""
    wall0 = time.perf_counter()
    task = make_task(cfg.task, cameras=needs_cameras(cfg))
    if cfg.obs not in task.observation_kinds:
        raise ValueError(f"task {cfg.task} has no {cfg.obs!r} observations")
    excluded = {tuple(c) for c in task.heldout_configs()}  # all of them, whatever the limit
    heldout = task.heldout_configs()[:cfg.heldout_limit]
    streams = SeedStreams(cfg.seed)
    method = make_method(cfg)

    def sample_resets(n: int) -> np.ndarray:
        return task.sample_configs(streams.resets, n, exclude=excluded)

    d0_configs = task.sample_configs(streams.d0, cfg.d0_size, exclude=excluded)
    data = collect_demonstrations(task, cfg.obs, d0_configs)
    policy = make_task_policy(task, cfg.obs, cfg)

    t = time.perf_counter()
    eta, _ = fit_policy(policy, data, streams.policy_seed(0), cfg.flag.eta_quantile)
    curve = [success_rate(task, policy, cfg.obs, heldout)]
    initial_shared = time.perf_counter() - t

    budget = DemonstrationBudget(cfg.budget)
    rounds: list[dict[str, Any]] = []
    stopped_early: str | None = None
    bar = _progress(cfg, progress)
    round_index = 0
    while not budget.exhausted:
        round_index += 1
        ctx = RoundContext(round_index, task, policy, cfg.obs, eta, sample_resets, streams.method,
                           dataset=data, fit_seed=streams.policy_seed(round_index - 1))
        acquisition = method.acquire(ctx)
        if acquisition is None:
            stopped_early = f"round {round_index}: " + (
                method.stop_reason or f"no failure in {cfg.rollouts_per_round} rollouts")
            break
        t_expert = time.perf_counter()
        if acquisition.labelled_states is not None:
            demo = task.expert_labels(task.restore(acquisition.labelled_states), cfg.obs)
        else:
            start = (task.restore(acquisition.anchor_state) if acquisition.from_anchor
                     else task.reset(acquisition.config))
            demo = task.expert_demonstration(start, cfg.obs)
        goodness = float(np.mean(policy.loss(demo.observations, policy.targets(demo.actions))))
        budget.spend(demo.expert_steps)
        data.add(demo)
        expert_seconds = time.perf_counter() - t_expert

        t_shared = time.perf_counter()
        eta_used = eta
        eta, fit_seconds = fit_policy(policy, data, streams.policy_seed(round_index),
                                      cfg.flag.eta_quantile)
        curve.append(success_rate(task, policy, cfg.obs, heldout))
        shared = time.perf_counter() - t_shared
        rounds.append({
            "round": round_index, **acquisition.record,
            "eta": eta_used, "goodness": goodness, "expert_steps": demo.expert_steps,
            "expert_success": demo.success, "success_rate": curve[-1],
            "timings": {"shared_seconds": shared, "fit_seconds": fit_seconds,
                        "expert_seconds": expert_seconds, **acquisition.timings},
        })
        if bar is not None:
            bar.set_postfix(sr=f"{curve[-1]:.3f}", failures=acquisition.record.get("n_failures"))
            bar.update(1)
    if bar is not None:
        bar.close()

    return {
        "task": cfg.task, "obs": cfg.obs, "method": cfg.method, "seed": cfg.seed,
        "budget": cfg.budget, "d0_size": cfg.d0_size,
        "initial_success_rate": curve[0], "final_success_rate": curve[-1],
        "success_curve": curve,
        "demonstrations_used": budget.used, "expert_steps": budget.expert_steps,
        "total_expert_steps": budget.total_expert_steps,
        "stopped_early": stopped_early,
        "heldout_size": len(heldout),
        "fairness": {"d0_sha": fingerprint(d0_configs), "heldout_sha": fingerprint(heldout),
                     "expert": f"{cfg.task}:{type(task).__name__}.expert_actions",
                     "policy": type(policy).__name__},
        "rounds": rounds,
        "initial_shared_seconds": initial_shared,
        "wall_seconds": time.perf_counter() - wall0,
        "config": cfg.model_dump(),
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "torch": __import__("torch").__version__},
    }


def _progress(cfg: RunConfig, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=cfg.budget, desc=f"{cfg.task}/{cfg.obs}/{cfg.method} seed {cfg.seed}",
                unit="demo", file=sys.stderr, leave=False)
