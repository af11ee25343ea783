"""The benchmark harness: a grid of task x obs x method x seed x budget, run in parallel
processes, resumable (a run whose summary.json exists is skipped), then aggregated.

With ``graph`` every job runs through the node graph (``nodes.coordinator.run_graph``), in
a fresh process of its own (so the coordinator can fork its nodes before it loads ROS), on
a ROS domain no other running job of this bench holds; the summaries aggregate exactly
like in-process ones."""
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


def _run(job: Job, runs_dir: str, settings: dict[str, Any] | None = None,
         domains: Any = None) -> tuple[str, float]:
    """One job; ``domains`` (a queue of free ROS domain ids) runs it through the graph."""
    from diseil_ros.config import load_config
    from diseil_ros.runner.summary import write_summary

    start = time.perf_counter()
    overrides: dict[str, Any] = {**(settings or {}), "obs": job.obs, "method": job.method,
                                 "seed": job.seed, "budget": job.budget}
    if os.environ.get("DISEIL_BENCH_TINY"):  # the harness's own tests: small and fast
        overrides.update(rollouts_per_round=12, d0_size=10, policy={"train_steps": 40})
    cfg = load_config(task=job.task, overrides=overrides)
    out = Path(runs_dir) / job.name
    if domains is None:
        from diseil_ros.runner.loop import run_in_process

        write_summary(run_in_process(cfg, progress=False), out)
    else:
        import shutil

        from diseil_ros.nodes.coordinator import run_graph

        shutil.rmtree(out, ignore_errors=True)  # an unfinished earlier try of this job
        domain = domains.get()
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        try:
            run_graph(cfg, out)  # writes out/summary.json from the bags
        finally:
            domains.put(domain)
    return job.name, time.perf_counter() - start


def first_domain(workers: int) -> int:
    """The first of ``workers`` ROS domains for a graph bench, chosen from this process id
    so that two benches on one machine are unlikely to share one (ids stay <= 232)."""
    return 20 + (os.getpid() * 7) % (200 - workers)


def grid(tasks, obs, methods, seeds: int, budgets) -> list[Job]:
    return [Job(t, o, m, s, b) for t in tasks for o in obs for b in budgets for m in methods
            for s in range(seeds)]


def run_bench(jobs: list[Job], out: Path, workers: int = 2,
              overrides: dict[str, Any] | None = None, aggregate_only: bool = False,
              graph: bool = False) -> dict[str, Any]:
    """Run what is not done yet (``overrides``: config values every run takes), then
    aggregate everything in ``jobs``; with ``aggregate_only``, run nothing and aggregate
    the finished ones (a partial grid, e.g. while the rest runs elsewhere); with ``graph``,
    run each job through the node graph."""
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    todo = [j for j in jobs if not (runs_dir / j.name / "summary.json").exists()]
    if aggregate_only:
        print(f"bench: aggregating {len(jobs) - len(todo)} finished runs; not run: "
              f"{', '.join(j.name for j in todo) or 'none'}", file=sys.stderr, flush=True)
        jobs, todo = [j for j in jobs if j not in todo], []
    print(f"bench: {len(jobs)} runs, {len(jobs) - len(todo)} already done, {len(todo)} to run "
          f"on {workers} processes", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    if todo:
        pool_args: dict[str, Any] = {}
        domains = None
        if graph:
            context = multiprocessing.get_context("spawn")
            domains = context.Manager().Queue()
            for i in range(workers):
                domains.put(first_domain(workers) + i)
            pool_args = {"mp_context": context, "max_tasks_per_child": 1}
        with ProcessPoolExecutor(workers, **pool_args) as pool:
            futures = [pool.submit(_run, j, str(runs_dir), overrides, domains) for j in todo]
            for done, future in enumerate(as_completed(futures), start=1):
                name, seconds = future.result()
                elapsed = time.perf_counter() - t0
                eta = elapsed / done * (len(todo) - done)
                print(f"bench: [{done}/{len(todo)}] {name} {seconds:.1f} s "
                      f"(elapsed {elapsed:.0f} s, about {eta:.0f} s left)", file=sys.stderr, flush=True)
    summaries = [json.loads((runs_dir / j.name / "summary.json").read_text()) for j in jobs]
    results = aggregate(summaries)
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "table.md").write_text(table_markdown(results))
    (out / "goodness.md").write_text(goodness_markdown(results))
    (out / "paired.md").write_text(paired_markdown(results))
    figures = learning_curves(results, out) + budget_figure(results, out)
    print(f"bench: wrote {out / 'results.json'}, table.md, goodness.md, paired.md and "
          f"{len(figures)} figures in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return results
