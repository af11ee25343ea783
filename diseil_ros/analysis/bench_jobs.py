"""A bench job and what runs it: one run of the grid, in this process or through the node
graph, and the progress lines the bench prints (shared by local processes and Ray)."""
from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any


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


def run_job(job: Job, runs_dir: str, settings: dict[str, Any] | None = None,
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
        from diseil_ros.runner.in_process import run_in_process

        write_summary(run_in_process(cfg, progress=False), out)
    else:
        import shutil

        from diseil_ros.graph.coordinator import run_graph

        shutil.rmtree(out, ignore_errors=True)  # an unfinished earlier try of this job
        # the coordinator takes a ROS domain no other run on this host holds (nodes.domains)
        os.environ.pop("ROS_DOMAIN_ID", None)
        run_graph(cfg, out)  # writes out/summary.json from the bags
    return job.name, time.perf_counter() - start


def run_job_in_fresh_process(job: Job, runs_dir: str, settings: dict[str, Any] | None = None,
                             graph: bool = True) -> tuple[str, float]:
    """``run_job`` in a spawned process started for this job alone, waited for here.

    A graph job needs a fresh process (the coordinator forks its nodes before it loads
    ROS). ProcessPoolExecutor's ``max_tasks_per_child=1`` gives one too, but CPython 3.11
    sometimes takes a worker that leaves at its task limit for one that died, and breaks
    the whole pool (cpython#115634, #119592): every job still queued then failed with
    BrokenProcessPool. Here a job's process ending is the job's own outcome: its error,
    or how it ended when it sent nothing (an exit code or a signal's name)."""
    context = multiprocessing.get_context("spawn")
    receive, send = context.Pipe(duplex=False)
    process = context.Process(target=_run_and_send, args=(send, job, runs_dir, settings, graph),
                              name=f"diseil-bench-{job.name}")
    process.start()
    send.close()  # the child holds the only sending end: its death ends recv() with EOFError
    try:
        outcome = receive.recv()
    except EOFError:
        outcome = None
    finally:
        receive.close()
        process.join()
    if outcome is None:
        raise RuntimeError(f"its process ended with {_how_it_ended(process.exitcode)} and "
                           "sent no result")
    if outcome[0] == "error":
        raise RuntimeError(outcome[1])
    name, seconds = outcome[1]
    return str(name), float(seconds)


def _run_and_send(send: Any, job: Job, runs_dir: str, settings: dict[str, Any] | None,
                  graph: bool) -> None:
    try:
        outcome: tuple[str, Any] = ("done", run_job(job, runs_dir, settings, graph))
    except BaseException as err:  # noqa: BLE001 - the parent reports it as the job's failure
        outcome = ("error", f"{type(err).__name__}: {err}")
    send.send(outcome)
    send.close()


def _how_it_ended(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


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
