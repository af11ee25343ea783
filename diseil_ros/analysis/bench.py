"""The benchmark harness: a grid of task x obs x method x seed x budget, run in parallel
processes or as Ray tasks on a cluster (``bench_ray``), resumable (a run whose
summary.json exists is skipped), then aggregated.

With ``graph`` every job runs through the node graph (``graph.coordinator.run_graph``), in
a fresh process of its own (so the coordinator can fork its nodes before it loads ROS), on
a ROS domain no other run on its host holds (``nodes.domains``); the summaries aggregate
exactly like in-process ones."""
from __future__ import annotations

import json
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from diseil_ros.core.records import read_summary
from diseil_ros.analysis.aggregate import aggregate
from diseil_ros.analysis.bench_jobs import (Job, job_overrides, report_done, report_failed,
                                            run_job, run_job_in_fresh_process)
from diseil_ros.analysis.report import (budget_figure, goodness_markdown, learning_curves,
                                        paired_markdown, table_markdown)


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
        sent = job_overrides(overrides)
        # a graph job runs in a fresh process of its own (``run_job_in_fresh_process``),
        # which a thread here waits for
        pool: Executor = ThreadPoolExecutor(workers) if graph else ProcessPoolExecutor(workers)
        runner = run_job_in_fresh_process if graph else run_job
        with pool:
            futures = {pool.submit(runner, j, str(runs_dir), sent, graph): j for j in todo}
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
