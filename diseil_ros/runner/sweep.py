"""The behaviour-cloning data-scaling sweep that sets |D0| (Appendix A, starting-competence band).

A pool of expert demonstrations is collected from collection resets; behaviour cloning is
fitted on each nested prefix of the pool and evaluated on the validation set (never the
held-out one, which only measures reported results); the prefix whose success rate is
closest to the target (50 %) is chosen, ties to the smaller.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from diseil_ros.config import RunConfig
from diseil_ros.policies import make_task_policy
from diseil_ros.acquisition.dataset import collect_demonstrations, fit_policy
from diseil_ros.runner.loop import needs_cameras
from diseil_ros.acquisition.rollout import success_rate
from diseil_ros.runner.seeds import SeedStreams
from diseil_ros.tasks import make_task

DEFAULT_SIZES = (2, 4, 8, 12, 16, 20, 24, 32, 40, 60, 80)


@dataclass(frozen=True)
class SweepResult:
    sizes: list[int]
    success_rates: list[float]  # mean over seeds, per size
    per_seed: list[list[float]]
    chosen: int
    target: float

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
        per_seed = [sweep_row(cfg, sizes, offset, lambda: bar.update(1)) for offset in offsets]
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(min(jobs, seeds)) as pool:
            futures = {pool.submit(sweep_row, cfg, sizes, offset): offset for offset in offsets}
            rows: dict[int, list[float]] = {}
            for future in as_completed(futures):
                rows[futures[future]] = future.result()
                bar.update(len(sizes))
            per_seed = [rows[offset] for offset in offsets]
    bar.close()
    means = np.mean(per_seed, axis=0)
    chosen = sizes[int(np.argmin(np.abs(means - target)))]
    return SweepResult(list(sizes), [float(m) for m in means], per_seed, chosen, target)


def sweep_row(cfg: RunConfig, sizes: tuple[int, ...], offset: int,
              fitted: Callable[[], object] | None = None) -> list[float]:
    """Validation success of behaviour cloning on each prefix of run seed cfg.seed + offset's
    pool; ``fitted`` is called after each size is fitted and evaluated."""
    task = make_task(cfg.task, cameras=needs_cameras(cfg))
    excluded = task.reserved_layouts()
    validation = task.validation_configs()[:cfg.heldout_limit]
    streams = SeedStreams(cfg.seed + offset)
    pool = task.sample_configs(streams.d0, sizes[-1], exclude=excluded)
    row = []
    for size in sizes:
        data = collect_demonstrations(task, cfg.obs, pool[:size])
        policy = make_task_policy(task, cfg.obs, cfg)
        fit_policy(policy, data, streams.policy_seed(0), cfg.flag.eta_quantile)
        row.append(success_rate(task, policy, cfg.obs, validation))
        if fitted is not None:
            fitted()
    return row
