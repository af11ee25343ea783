"""A local Ray cluster of one-CPU nodes, each its own `ray start --block` process, inside a
network namespace (``test.netns``): Ray's GCS and raylet bind every interface, and there
that is the namespace's loopback alone. Stopped with the namespace (``close`` kills what
runs in it)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from .netns import NetworkNamespace

RAY = str(Path(sys.executable).parent / "ray")
HEAD = "127.0.0.1:6379"  # the namespace's own loopback: no other server can hold it


def ray_env(**extra: str) -> dict[str, str]:
    env = os.environ.copy()
    env.update(RAY_USAGE_STATS_ENABLED="0", PYTHONUNBUFFERED="1", **extra)
    return env


def start_cluster(ns: NetworkNamespace, nodes: int, temp_dir: str) -> list[subprocess.Popen]:
    """A head and ``nodes - 1`` more nodes with one CPU each, as `ray start --block`
    processes in ``ns``; returns once the head counts them all."""
    common = ["--num-cpus", "1", "--num-gpus", "0", "--object-store-memory", str(200 << 20),
              "--disable-usage-stats", "--block"]
    log = open(Path(temp_dir) / "cluster.log", "w")
    procs = [ns.popen([RAY, "start", "--head", "--port", HEAD.split(":")[1],
                       "--include-dashboard", "false", "--temp-dir", temp_dir, *common],
                      env=ray_env(), stdout=log, stderr=subprocess.STDOUT)]
    for _ in range(nodes - 1):
        _wait_for_nodes(ns, len(procs), procs)
        procs.append(ns.popen([RAY, "start", "--address", HEAD, *common], env=ray_env(),
                              stdout=log, stderr=subprocess.STDOUT))
    _wait_for_nodes(ns, nodes, procs)
    return procs


def _wait_for_nodes(ns: NetworkNamespace, count: int, procs: list[subprocess.Popen],
                    timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert all(p.poll() is None for p in procs), "a ray start process exited"
        status = subprocess.run(ns.command([RAY, "status", "--address", HEAD]),
                                capture_output=True, text=True, env=ray_env())
        active = status.stdout.split("Pending:")[0]
        if active.count(" node_") >= count:
            return
        time.sleep(1)
    raise AssertionError(f"the Ray cluster did not reach {count} nodes in {timeout:.0f} s")


def without_wall_times(value: Any) -> Any:
    """A results.json without its wall times: what two engines running one grid share."""
    if isinstance(value, dict):
        return {k: without_wall_times(v) for k, v in value.items() if k != "wall_seconds"}
    return value
