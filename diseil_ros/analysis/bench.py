"""The benchmark harness: a grid of task x obs x method x seed x budget, run in parallel
processes or as Ray tasks on a cluster (``bench_ray``), resumable (a run whose
summary.json exists is skipped), then aggregated.

With ``graph`` every job runs through the node graph (``nodes.coordinator.run_graph``), in
a fresh process of its own (so the coordinator can fork its nodes before it loads ROS), on
a ROS domain no other run on its host holds (``nodes.domains``); the summaries aggregate
exactly like in-process ones."""
from __future__ import annotations

import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from diseil_ros.core.records import read_summary
from diseil_ros.analysis.aggregate import aggregate
from diseil_ros.analysis.report import (budget_figure, goodness_markdown, learning_curves,
                                        paired_markdown, table_markdown)


@dataclass(frozen=True)
class Job:
    task: str
    obs: str
    method: str
    seed: int
    budget: int

    @property
    def name(self) -> str:
        return f"{self.task}-{self.obs}-{self.method}-B{self.budget}-s{self.seed}"


# the harness's own tests (DISEIL_BENCH_TINY=1): small and fast
TINY_OVERRIDES: dict[str, Any] = {"rollouts_per_round": 12, "d0_size": 10,
                                  "policy": {"train_steps": 40}}


def job_overrides(overrides: dict[str, Any] | None) -> dict[str, Any]:
    """The config values every job of this bench takes, as the driver sends them."""
    return {**(overrides or {}), **(TINY_OVERRIDES if os.environ.get("DISEIL_BENCH_TINY") else {})}


def _run(job: Job, runs_dir: str, settings: dict[str, Any] | None = None,
         graph: bool = False) -> tuple[str, float]:
    """One job, in this process or (``graph``) through the node graph; a graph job must
    run in a process of its own (the coordinator forks its nodes before it loads ROS)."""
    from diseil_ros.config import load_config
    from diseil_ros.runner.summary import write_summary

    start = time.perf_counter()
    overrides: dict[str, Any] = {**(settings or {}), "obs": job.obs, "method": job.method,
                                 "seed": job.seed, "budget": job.budget}
    cfg = load_config(task=job.task, overrides=overrides)
    out = Path(runs_dir) / job.name
    if not graph:
        from diseil_ros.runner.loop import run_in_process

        write_summary(run_in_process(cfg, progress=False), out)
    else:
        import shutil

        from diseil_ros.nodes.coordinator import run_graph

        shutil.rmtree(out, ignore_errors=True)  # an unfinished earlier try of this job
        # the coordinator takes a ROS domain no other run on this host holds (nodes.domains)
        os.environ.pop("ROS_DOMAIN_ID", None)
        run_graph(cfg, out)  # writes out/summary.json from the bags
    return job.name, time.perf_counter() - start


def report_done(done: int, total: int, name: str, seconds: float, t0: float,
                where: str = "") -> None:
    """The progress line of a finished job (``where``: the node it ran on)."""
    elapsed = time.perf_counter() - t0
    eta = elapsed / done * (total - done)
    print(f"bench: [{done}/{total}] {name} {seconds:.1f} s{f' on {where}' if where else ''} "
          f"(elapsed {elapsed:.0f} s, about {eta:.0f} s left)", file=sys.stderr, flush=True)


def report_failed(done: int, total: int, name: str, why: str) -> None:
    print(f"bench: [{done}/{total}] {name} FAILED: {why}", file=sys.stderr, flush=True)


def grid(tasks, obs, methods, seeds: int, budgets, first_seed: int = 0) -> list[Job]:
    return [Job(t, o, m, s, b) for t in tasks for o in obs for b in budgets for m in methods
            for s in range(first_seed, first_seed + seeds)]


def run_bench(jobs: list[Job], out: Path, workers: int = 2,
              overrides: dict[str, Any] | None = None, aggregate_only: bool = False,
              graph: bool = False, ray: str | None = None, ray_cpus: float = 1.0,
              ray_gpus: float = 0.0) -> dict[str, Any]:
    """Run what is not done yet (``overrides``: config values every run takes), then
    aggregate everything in ``jobs``; with ``aggregate_only``, run nothing and aggregate
    the finished ones (a partial grid, e.g. while the rest runs elsewhere); with ``graph``,
    run each job through the node graph. ``ray`` (a cluster address, or 'auto'): run the
    jobs as Ray tasks holding ``ray_cpus`` CPUs and ``ray_gpus`` GPUs each
    (``analysis.bench_ray``) instead of on ``workers`` local processes. A job that fails
    does not stop the others; the bench then says which failed and aggregates nothing."""
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    todo = [j for j in jobs if not (runs_dir / j.name / "summary.json").exists()]
    if aggregate_only:
        print(f"bench: aggregating {len(jobs) - len(todo)} finished runs; not run: "
              f"{', '.join(j.name for j in todo) or 'none'}", file=sys.stderr, flush=True)
        jobs, todo = [j for j in jobs if j not in todo], []
    where = f"Ray ({ray})" if ray else f"{workers} processes"
    print(f"bench: {len(jobs)} runs, {len(jobs) - len(todo)} already done, {len(todo)} to run "
          f"on {where}", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    failed: list[str] = []
    if todo and ray:
        from diseil_ros.analysis.bench_ray import run_on_ray

        failed = run_on_ray(todo, runs_dir, job_overrides(overrides), graph, ray, ray_cpus,
                            ray_gpus)
    elif todo:
        # a graph job needs a fresh process: the coordinator forks its nodes before ROS loads
        pool_args: dict[str, Any] = {"mp_context": multiprocessing.get_context("spawn"),
                                     "max_tasks_per_child": 1} if graph else {}
        sent = job_overrides(overrides)
        with ProcessPoolExecutor(workers, **pool_args) as pool:
            futures = {pool.submit(_run, j, str(runs_dir), sent, graph): j for j in todo}
            for done, future in enumerate(as_completed(futures), start=1):
                try:
                    name, seconds = future.result()
                except Exception as err:
                    why = f"{type(err).__name__}: {err}"
                    failed.append(f"{futures[future].name}: {why}")
                    report_failed(done, len(todo), futures[future].name, why)
                    continue
                report_done(done, len(todo), name, seconds, t0)
    if failed:
        # each failure's reason again here: the progress lines above may be long gone
        raise RuntimeError(f"{len(failed)} of {len(todo)} runs failed ({'; '.join(failed)}); "
                           "the others are saved, and the same command runs only what is "
                           "not done")
    print(f"bench: {len(todo)} runs in {time.perf_counter() - t0:.1f} s", file=sys.stderr,
          flush=True)
    summaries = [read_summary((runs_dir / j.name / "summary.json").read_text(),
                              str(runs_dir / j.name / "summary.json")) for j in jobs]
    results = aggregate(summaries)
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "table.md").write_text(table_markdown(results))
    (out / "goodness.md").write_text(goodness_markdown(results))
    (out / "paired.md").write_text(paired_markdown(results))
    figures = learning_curves(results, out) + budget_figure(results, out)
    print(f"bench: wrote {out / 'results.json'}, table.md, goodness.md, paired.md and "
          f"{len(figures)} figures in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return results
