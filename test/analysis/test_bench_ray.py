"""The bench on a real two-node Ray cluster (``test.ray_cluster``): a head and a second
node, each its own `ray start` process with one CPU, inside a network namespace of the
test's own."""
import json
import os
import subprocess
import sys
import tempfile

import pytest

from diseil_ros.analysis.bench import Job, run_bench

from ..netns import NetworkNamespace, skip_unless_root_with_ip
from ..ray_cluster import HEAD, ray_env, start_cluster, without_wall_times

GRID = ["--task", "gridworld", "--obs", "state", "--methods", "diseil,a2-random",
        "--seeds", "2", "--budget", "1"]  # the 4 jobs of test_bench's grid


@pytest.fixture
def ray_namespace():
    skip_unless_root_with_ip()
    ns = NetworkNamespace(f"diseil-ray-{os.getpid()}")
    yield ns
    ns.close()


def test_a_two_node_ray_cluster_runs_the_grid_as_the_process_pool_does(tmp_path, monkeypatch,
                                                                       ray_namespace):
    monkeypatch.setenv("DISEIL_BENCH_TINY", "1")
    jobs = [Job("gridworld", "state", m, s, 1) for m in ("diseil", "a2-random") for s in range(2)]
    pool = run_bench(jobs, tmp_path / "pool", workers=2)

    with tempfile.TemporaryDirectory(prefix="dr", dir="/tmp") as temp_dir:  # short: sockets
        start_cluster(ray_namespace, 2, temp_dir)
        out = tmp_path / "ray"
        tiny = ray_env(DISEIL_BENCH_TINY="1")
        bench = ray_namespace.run(sys.executable, "-m", "diseil_ros.cli", "bench", *GRID,
                                  "--out", str(out), "--ray", HEAD, env=tiny, timeout=300)
        bad = subprocess.run(ray_namespace.command(
            [sys.executable, "-m", "diseil_ros.cli", "bench", *GRID[:-2], "--seeds", "1",
             "--budget=1,-1", "--out", str(out), "--ray", HEAD]),
            env=tiny, capture_output=True, text=True, timeout=300)
        no_gpu = subprocess.run(ray_namespace.command(
            [sys.executable, "-m", "diseil_ros.cli", "bench", *GRID, "--seeds", "3", "--out",
             str(out), "--ray", HEAD, "--ray-gpus", "1"]),
            env=tiny, capture_output=True, text=True, timeout=300)
    assert "2 nodes, 2 CPUs, 0 GPUs" in bench.stderr, bench.stderr
    where = {line.split(" on ")[1].split(" (elapsed")[0] for line in bench.stderr.splitlines()
             if line.startswith("bench: [")}
    assert len(where) == 2, bench.stderr  # both nodes ran jobs
    ray_results = json.loads((out / "results.json").read_text())
    assert without_wall_times(ray_results) == without_wall_times(pool)
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(j.name for j in jobs)
    assert all((out / "runs" / j.name / "summary.json").is_file() for j in jobs)
    # a job that fails on its node is named, the done ones are not run again, nothing is lost
    assert bad.returncode == 2, bad.stderr
    assert "4 runs, 2 already done, 2 to run" in bad.stderr, bad.stderr
    verdict = next(line for line in bad.stderr.splitlines() if "runs failed" in line)
    assert "2 of 2 runs failed" in verdict and "gridworld-state-diseil-B-1-s0" in verdict \
        and "gridworld-state-a2-random-B-1-s0" in verdict, bad.stderr
    assert bad.stderr.count("FAILED: ") == 2 and "Traceback" not in bad.stderr, bad.stderr
    assert json.loads((out / "results.json").read_text()) == ray_results
    # a job no node can hold is refused before anything is submitted
    assert no_gpu.returncode == 2 and "no node of the Ray cluster has 1 CPUs and 1 GPUs" \
        in no_gpu.stderr, no_gpu.stderr
    assert not (out / "runs" / "gridworld-state-diseil-B1-s2").exists()
