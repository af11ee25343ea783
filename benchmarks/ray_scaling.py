"""Bench wall time for one 8-job grid on a local Ray cluster of 1 and of 2 one-CPU nodes,
beside the process pool with 1 and 2 processes, and whether all four results.json agree
(wall times aside). Each cluster runs in a network namespace of its own (``test.ray_cluster``),
so it needs root and iproute2.

    .venv/bin/python benchmarks/ray_scaling.py [--out results/ray_scaling]

Writes OUT.json, OUT.md and OUT.png. The wall time is the whole `diseil bench` command: for
Ray, from connecting to the cluster to the aggregated tables, with the cluster already up.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the test helpers

from test.netns import NetworkNamespace  # noqa: E402
from test.ray_cluster import HEAD, ray_env, start_cluster, without_wall_times  # noqa: E402

# 4 methods x 2 seeds, the shipped GridWorld settings at B = 10
GRID = ["--task", "gridworld", "--obs", "state",
        "--methods", "diseil,a2-random,a3-greedy,safedagger", "--seeds", "2", "--budget", "10"]
CLI = [sys.executable, "-m", "diseil_ros.cli"]


def bench(command: list[str], out: Path, env: dict[str, str]) -> dict[str, Any]:
    """One `diseil bench` of the grid: its wall time, the mean job time, its results."""
    start = time.perf_counter()
    done = subprocess.run(command + ["--out", str(out)], env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"bench failed:\n{done.stderr[-3000:]}")
    jobs = [float(line.split("] ", 1)[1].split()[1]) for line in done.stderr.splitlines()
            if line.startswith("bench: [")]
    return {"wall_seconds": round(seconds, 1), "job_seconds_mean": round(sum(jobs) / len(jobs), 2),
            "results": json.loads((out / "results.json").read_text())}


def on_ray(nodes: int, out: Path) -> dict[str, Any]:
    ns = NetworkNamespace(f"diseil-scale-{os.getpid()}-{nodes}")
    try:
        with tempfile.TemporaryDirectory(prefix="dr", dir="/tmp") as temp_dir:
            start_cluster(ns, nodes, temp_dir)
            return bench(ns.command(CLI + ["bench", *GRID, "--ray", HEAD]), out, ray_env())
    finally:
        ns.close()


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2))
    units = {"Ray": ("node", "nodes"), "process pool": ("process", "processes")}
    labels = [f"{r['engine']}\n{r['workers']} {units[r['engine']][r['workers'] > 1]}"
              for r in rows]
    bars = ax.bar(labels, [r["wall_seconds"] for r in rows],
                  color=["#9aa5b1" if r["engine"] != "Ray" else "#2f6fb0" for r in rows])
    ax.bar_label(bars, fmt="%.0f s")
    ax.set_ylim(0, 1.15 * max(r["wall_seconds"] for r in rows))
    ax.set_ylabel("bench wall time (s)")
    ax.set_title("8-job GridWorld grid (4 methods x 2 seeds, B = 10), one CPU per worker",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results/ray_scaling"))
    parser.add_argument("--figure-only", action="store_true",
                        help="redraw OUT.png from OUT.json, running nothing")
    args = parser.parse_args()
    if args.figure_only:
        figure(json.loads(args.out.with_suffix(".json").read_text())["rows"],
               args.out.with_suffix(".png"))
        return
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as scratch:
        for processes in (1, 2):
            measured = bench(CLI + ["bench", *GRID, "--jobs", str(processes)],
                             Path(scratch) / f"pool{processes}", os.environ.copy())
            rows.append({"engine": "process pool", "workers": processes, **measured})
            print(rows[-1]["engine"], processes, rows[-1]["wall_seconds"], file=sys.stderr)
        for nodes in (1, 2):
            measured = on_ray(nodes, Path(scratch) / f"ray{nodes}")
            rows.append({"engine": "Ray", "workers": nodes, **measured})
            print("Ray", nodes, rows[-1]["wall_seconds"], file=sys.stderr)
    reference = without_wall_times(rows[0]["results"])
    same = all(without_wall_times(r.pop("results")) == reference for r in rows)
    ray1, ray2 = (r["wall_seconds"] for r in rows if r["engine"] == "Ray")
    report = {"grid": " ".join(GRID), "jobs": 8, "machine": f"{os.cpu_count()} CPUs, "
              f"{platform.machine()}", "command": "sudo .venv/bin/python benchmarks/ray_scaling.py",
              "rows": rows, "results_identical": same, "ray_speedup_2_vs_1": round(ray1 / ray2, 2)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n")
    lines = [f"# Bench scaling: {report['grid']}", "",
             f"Measured on this machine ({report['machine']}) with `{report['command']}`.", "",
             "| engine | workers | bench wall time (s) | mean job time (s) |", "|---|---|---|---|"]
    lines += [f"| {r['engine']} | {r['workers']} | {r['wall_seconds']} | {r['job_seconds_mean']} |"
              for r in rows]
    lines += ["", f"Ray, 2 nodes against 1: {report['ray_speedup_2_vs_1']}x. results.json "
              f"{'identical' if same else 'DIFFERENT'} across all four (wall times aside)."]
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    figure(rows, args.out.with_suffix(".png"))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
