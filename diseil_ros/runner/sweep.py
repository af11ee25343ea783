"""The behaviour-cloning data-scaling sweep that sets |D0| (Appendix A, starting-competence band).

A pool of expert demonstrations is collected from collection resets; behaviour cloning is
fitted on each nested prefix of the pool and evaluated on the validation set (never the
held-out one, which only measures reported results); the prefix whose success rate is
closest to the target (50 %) is chosen, ties to the smaller. Beside each, how well the fit
matches its own data (``training_fit``), so that a learner that underfits (wrong on its
training states too) can be told from one that does not generalise.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from diseil_ros.config import RunConfig
from diseil_ros.policies import make_task_policy
from diseil_ros.acquisition.dataset import Dataset, collect_demonstrations, fit_policy
from diseil_ros.runner.loop import needs_cameras
from diseil_ros.acquisition.rollout import success_rate
from diseil_ros.runner.seeds import SeedStreams
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import Task

if TYPE_CHECKING:
    from diseil_ros.policies import Policy

DEFAULT_SIZES = (2, 4, 8, 12, 16, 20, 24, 32, 40, 60, 80)


@dataclass(frozen=True)
class SweepResult:
    sizes: list[int]
    success_rates: list[float]  # mean over seeds, per size
    per_seed: list[list[float]]
    chosen: int
    target: float
    training_error: list[float] | None = None  # mean over seeds, per size (training_fit)
    training_success: list[float] | None = None

    BAND_HALF_WIDTH = 0.25
    """How far from the target the chosen size's success may sit and still be inside the
    starting-competence band (the paper's round-zero rates span 43-67 %)."""

    @property
    def chosen_success_rate(self) -> float:
        return self.success_rates[self.sizes.index(self.chosen)]

    @property
    def in_band(self) -> bool:
        """Whether the chosen |D0| starts the policy inside the band: when no size does,
        every method would start from (nearly) all-failure or all-success, and a bench at
        that |D0| cannot tell methods apart."""
        return abs(self.chosen_success_rate - self.target) <= self.BAND_HALF_WIDTH


def sweep_d0(cfg: RunConfig, sizes: tuple[int, ...] = DEFAULT_SIZES, seeds: int = 3,
             target: float = 0.5, jobs: int = 1, progress: bool = False) -> SweepResult:
    """Sweep ``seeds`` D0 pools (run seeds cfg.seed, cfg.seed + 1, ...), ``jobs`` of them at
    once in separate processes; a pool's row does not depend on which process fits it.
    ``progress`` shows a bar (with an ETA) over the (seed, size) fits on stderr."""
    if not sizes or min(sizes) < 1:
        raise ValueError(f"prefix sizes must be positive, got {sizes}")
    if seeds < 1:
        raise ValueError(f"the sweep needs at least one seed, got {seeds}")
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    sizes = tuple(sorted(set(sizes)))
    offsets = range(seeds)
    from tqdm import tqdm

    bar = tqdm(total=seeds * len(sizes), desc=f"sweep-d0 {cfg.task}/{cfg.obs}", unit="fit",
               disable=not progress)
    if jobs == 1 or seeds == 1:
        rows = [sweep_row(cfg, sizes, offset, lambda: bar.update(1)) for offset in offsets]
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(min(jobs, seeds)) as pool:
            futures = {pool.submit(sweep_row, cfg, sizes, offset): offset for offset in offsets}
            done: dict[int, SweepRow] = {}
            for future in as_completed(futures):
                done[futures[future]] = future.result()
                bar.update(len(sizes))
            rows = [done[offset] for offset in offsets]
    bar.close()
    per_seed = [row.validation_success for row in rows]
    means = np.mean(per_seed, axis=0)
    chosen = sizes[int(np.argmin(np.abs(means - target)))]

    def mean_of(name: str) -> list[float]:
        return [float(m) for m in np.mean([getattr(r, name) for r in rows], axis=0)]

    return SweepResult(list(sizes), [float(m) for m in means], per_seed, chosen, target,
                       mean_of("training_error"), mean_of("training_success"))


@dataclass(frozen=True)
class SweepRow:
    """One pool's prefixes: validation success, and the fit to the prefix's own data."""

    validation_success: list[float]
    training_error: list[float]
    training_success: list[float]


TRAINING_STARTS = 20  # training starts rolled out per fit, at most


def sweep_row(cfg: RunConfig, sizes: tuple[int, ...], offset: int,
              fitted: Callable[[], object] | None = None) -> SweepRow:
    """Behaviour cloning on each prefix of run seed cfg.seed + offset's pool: its validation
    success and its training fit; ``fitted`` is called after each size is fitted and
    evaluated. The pool is collected once: a prefix's demonstrations are the pool's first."""
    task = make_task(cfg.task, cameras=needs_cameras(cfg))
    validation = task.validation_configs()[:cfg.heldout_limit]
    streams = SeedStreams(cfg.seed + offset)
    pool = d0_pool(task, cfg.seed + offset, sizes[-1])
    demos = collect_demonstrations(task, cfg.obs, pool)
    row = SweepRow([], [], [])
    for size in sizes:
        data = Dataset(demos.observations[:size], demos.actions[:size])
        policy = make_task_policy(task, cfg.obs, cfg)
        fit_policy(policy, data, streams.policy_seed(0), cfg.flag.eta_quantile)
        row.validation_success.append(success_rate(task, policy, cfg.obs, validation))
        error, success = training_fit(task, policy, cfg.obs, data, pool[:min(size, TRAINING_STARTS)])
        row.training_error.append(error)
        row.training_success.append(success)
        if fitted is not None:
            fitted()
    return row


def d0_pool(task: Task[Any], seed: int, size: int) -> np.ndarray:
    """The first ``size`` collection starts of run seed ``seed``'s D0 stream (never a
    held-out or validation start): the pool the sweep's prefixes come from."""
    return task.sample_configs(SeedStreams(seed).d0, size, exclude=task.reserved_layouts())


def training_fit(task: Task[Any], policy: Policy, obs_kind: str, data: Dataset,
                 starts: np.ndarray) -> tuple[float, float]:
    """(``action_error`` on the training states, success from training starts)."""
    obs, actions = data.arrays()
    error = action_error(task, obs_kind, obs, policy.predict(obs), actions)
    return error, success_rate(task, policy, obs_kind, starts)


def action_error(task: Task[Any], obs_kind: str, observations: np.ndarray, predicted: np.ndarray,
                 actions: np.ndarray) -> float:
    """The share of states whose predicted action is not the expert's (discrete), or points
    more than 45 degrees away from it (continuous: directions from the task's action origin,
    Push-T's pusher, or from zero for the robots' deltas; NaN for Push-T images, which do
    not hold the pusher's position)."""
    if task.action_kind == "discrete":
        return float(np.mean(predicted != actions))
    if task.action_origin is not None and obs_kind != "state":
        return float("nan")
    origin = np.zeros_like(actions) if task.action_origin is None else \
        observations[:, list(task.action_origin)]
    a, b = predicted - origin, actions - origin
    cos = (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-12)
    return float(np.mean(cos < np.cos(np.pi / 4)))
