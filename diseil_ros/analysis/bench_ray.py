"""The bench's jobs as Ray tasks, for a grid larger than one machine (``diseil bench --ray``).

Each job is one Ray task that declares what it holds (``num_cpus``, ``num_gpus``). Its
worker process goes on to another job of the bench when it is done, as a process-pool
worker does (a fresh worker per job re-imports torch and the tasks). A task runs its job
into a scratch folder on whichever node runs it and returns the folder packed; the driver
unpacks it under ``runs/`` (summary.json last, so a job counts as done only once all of it
is there). The nodes need no shared file system, only diseil_ros
installed at the same commit. A job that fails is reported and the others go on; running
the same command again runs only what is not done.

A task that declares no GPU is not shown one (Ray 2.60 leaves ``CUDA_VISIBLE_DEVICES`` alone
for such a task, so ``policy.device: auto`` would take a GPU the scheduler never gave it).
A graph job runs ``run_graph`` in a spawned process of its own (the coordinator forks its
nodes, and a Ray worker has threads), on a ROS domain that no other job on that host holds
(``nodes.domains``)."""
from __future__ import annotations

import io
import os
import shutil
import socket
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

from diseil_ros.config import ConfigError

RAY_VERSION = "2.60.0"


def import_ray() -> Any:
    try:
        import ray
    except ImportError as err:
        raise ConfigError(f"--ray needs Ray: .venv/bin/pip install ray=={RAY_VERSION}") from err
    return ray


def run_job(job: Any, overrides: dict[str, Any] | None, graph: bool,
            gpus: float) -> tuple[str, float, str, bytes]:
    """One job on a Ray worker: (name, seconds, where it ran, its run folder as .tar.gz)."""
    if not gpus:
        os.environ["CUDA_VISIBLE_DEVICES"] = ""  # before torch looks
    from diseil_ros.analysis.bench_jobs import run_job, run_job_in_fresh_process

    with tempfile.TemporaryDirectory(prefix="diseil_ros-ray-") as scratch:
        if graph:
            name, seconds = run_job_in_fresh_process(job, scratch, overrides)
        else:
            name, seconds = run_job(job, scratch, overrides)
        packed = io.BytesIO()
        with tarfile.open(fileobj=packed, mode="w:gz") as tar:
            tar.add(Path(scratch) / name, arcname=name)
    import ray

    node = ray.get_runtime_context().get_node_id()[:8]
    return name, seconds, f"{socket.gethostname()} (Ray node {node})", packed.getvalue()


def unpack(runs_dir: Path, name: str, packed: bytes) -> None:
    """The run folder under runs_dir, replacing an unfinished earlier try; summary.json is
    moved in last."""
    staging = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=runs_dir))
    try:
        with tarfile.open(fileobj=io.BytesIO(packed), mode="r:gz") as tar:
            tar.extractall(staging, filter="data")
        folder, target = staging / name, runs_dir / name
        summary = folder / "summary.json"
        held = staging / "summary.json"
        summary.rename(held)
        shutil.rmtree(target, ignore_errors=True)
        folder.rename(target)
        held.rename(target / "summary.json")
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def run_on_ray(todo: list[Any], runs_dir: Path, overrides: dict[str, Any] | None, graph: bool,
               address: str, cpus: float, gpus: float) -> list[str]:
    """Run ``todo`` as Ray tasks on the cluster at ``address`` ('auto': the one this machine
    belongs to); returns each failed job's name and reason, each reported as it failed."""
    from diseil_ros.analysis.bench_jobs import report_done, report_failed

    ray = import_ray()
    if cpus <= 0 or gpus < 0:
        raise ConfigError(f"--ray-cpus must be > 0 and --ray-gpus >= 0, not {cpus} and {gpus}")
    try:
        ray.init(address=address, log_to_driver=False, configure_logging=False)
    except ConnectionError as err:
        raise ConfigError(f"--ray {address}: {err} (start one with `ray start --head`)") from None
    try:
        nodes = [n for n in ray.nodes() if n["Alive"]]
        total = ray.cluster_resources()
        print(f"bench: Ray cluster at {address}: {len(nodes)} nodes, "
              f"{total.get('CPU', 0):g} CPUs, {total.get('GPU', 0):g} GPUs; each job holds "
              f"{cpus:g} CPUs and {gpus:g} GPUs", file=sys.stderr, flush=True)
        if not any(n["Resources"].get("CPU", 0) >= cpus and n["Resources"].get("GPU", 0) >= gpus
                   for n in nodes):  # the job would wait for ever
            raise ConfigError(f"no node of the Ray cluster has {cpus:g} CPUs and {gpus:g} GPUs "
                              "for one job: lower --ray-cpus / --ray-gpus")
        task = ray.remote(num_cpus=cpus, num_gpus=gpus, max_retries=0)(run_job)
        pending = {task.remote(job, overrides, graph, gpus): job for job in todo}
        failed: list[str] = []
        t0 = time.perf_counter()
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(ready[0])
            done += 1
            try:
                name, seconds, host, packed = ray.get(ready[0])
            except Exception as err:  # a job's own error, as Ray re-raises it
                why = str(err).strip().splitlines()[-1]
                failed.append(f"{job.name}: {why}")
                report_failed(done, len(todo), job.name, why)
                continue
            unpack(runs_dir, name, packed)
            report_done(done, len(todo), name, seconds, t0, where=host)
        return failed
    finally:
        ray.shutdown()
