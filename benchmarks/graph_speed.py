"""Node graph against the in-process loop: same seed, same decisions, how much slower.

For each seed it runs `diseil run --in-process` and `diseil run` (the coordinator starting
the six nodes) as separate processes, one after the other on an idle machine, and records
the process wall time, the run's own wall time (from the first node answering to the last
bag closed), the per-round split, and whether both made the same decisions.

    .venv/bin/python benchmarks/graph_speed.py [--seeds 0 1 2] [--budget 20] [--baseline DIR]

With ``--baseline DIR`` (a checkout of another commit, set up with its own .venv) each seed
also runs that checkout's in-process and graph runs, interleaved with this one's, so that
the two are compared on the same machine at the same time (its timing drifts by tens of
per cent over an hour).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from diseil_ros.core.records import decisions


def timed_run(args: list[str], env: dict[str, str], checkout: Path | None = None
              ) -> tuple[float, dict]:
    out = Path(tempfile.mkdtemp(prefix="diseil-speed-")) / "run"
    python = str(checkout / ".venv" / "bin" / "python") if checkout else sys.executable
    if checkout is not None:  # the ROS wheels' bootstrapper sets these for this venv's libraries
        env = {k: v for k, v in env.items()
               if k not in ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")}
    start = time.perf_counter()
    subprocess.run([python, "-m", "diseil_ros.cli", "run", *args, "--out", str(out)],
                   env=env, check=True, capture_output=True, text=True, cwd=checkout)
    return time.perf_counter() - start, json.loads((out / "summary.json").read_text())


def per_round(summary: dict) -> dict[str, float]:
    keys = ["shared_seconds", "fit_seconds", "rollout_seconds", "method_seconds", "expert_seconds"]
    return {k: float(np.mean([r["timings"][k] for r in summary["rounds"]])) for k in keys}


def overhead_split(local_s: float, graph_s: float, local_round: dict[str, float],
                   graph_round: dict[str, float], rounds: int) -> dict[str, float]:
    """The graph's extra process seconds, split: per round, what its timed parts (fit and
    held-out evaluation, rollouts, the method, the expert) take longer than in process;
    the rest is start-up (the nodes' imports, forked beside each other, against the
    in-process run's before its first round) and shutdown."""
    round_overhead = sum(graph_round[k] - local_round[k] for k in graph_round if k != "fit_seconds")
    total = graph_s - local_s
    return {"overhead_s": total, "round_overhead_s": round_overhead,
            "startup_overhead_s": total - round_overhead * rounds}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--budget", type=int, default=20)
    parser.add_argument("--out", default="results/graph_speed")
    parser.add_argument("--baseline", type=Path, default=None,
                        help="a checkout of another commit, with its own .venv, run interleaved")
    args = parser.parse_args()
    env = os.environ.copy()
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(180 + os.getpid() % 40))
    rows = []
    for seed in args.seeds:
        common = ["--task", "gridworld", "--obs", "state", "--method", "diseil",
                  "--budget", str(args.budget), "--seed", str(seed)]
        local_s, local = timed_run(common + ["--in-process", "--no-progress"], env)
        graph_s, graph = timed_run(common, env)
        same = decisions(graph) == decisions(local)
        rounds = len(local["rounds"])
        local_round, graph_round = per_round(local), per_round(graph)
        rows.append({"seed": seed, "in_process_process_s": local_s, "graph_process_s": graph_s,
                     "rounds": rounds,
                     **overhead_split(local_s, graph_s, local_round, graph_round, rounds),
                     "in_process_run_s": local["wall_seconds"], "graph_run_s": graph["wall_seconds"],
                     "ratio_process": graph_s / local_s,
                     "ratio_run": graph["wall_seconds"] / local["wall_seconds"],
                     "same_decisions": same,
                     "per_round_in_process": local_round, "per_round_graph": graph_round})
        if args.baseline is not None:
            base_local_s, base_local = timed_run(common + ["--in-process", "--no-progress"], env,
                                                 args.baseline.resolve())
            base_graph_s, base_graph = timed_run(common, env, args.baseline.resolve())
            rows[-1].update(baseline_in_process_process_s=base_local_s,
                            baseline_graph_process_s=base_graph_s,
                            baseline_ratio_process=base_graph_s / base_local_s,
                            baseline_same_curve=base_graph["success_curve"] == graph["success_curve"]
                            and base_local["success_curve"] == local["success_curve"])
        print(json.dumps(rows[-1]), flush=True)
    baseline = f" --baseline {args.baseline}" if args.baseline else ""
    result = {"command": f"python benchmarks/graph_speed.py --seeds {' '.join(map(str, args.seeds))} "
                         f"--budget {args.budget}{baseline}",
              "budget": args.budget, "runs": rows,
              "mean_ratio_process": float(np.mean([r["ratio_process"] for r in rows])),
              "mean_graph_process_s": float(np.mean([r["graph_process_s"] for r in rows])),
              "mean_in_process_process_s": float(np.mean([r["in_process_process_s"] for r in rows])),
              "mean_startup_overhead_s": float(np.mean([r["startup_overhead_s"] for r in rows])),
              "mean_round_overhead_s": float(np.mean([r["round_overhead_s"] for r in rows]))}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(result, indent=2) + "\n")
    lines = [f"# Node graph vs in-process, GridWorld state, B = {args.budget}", "",
             f"Command: `{result['command']}`", "",
             "| seed | in-process (s) | graph (s) | ratio | run-only ratio | same decisions |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['seed']} | {r['in_process_process_s']:.1f} | {r['graph_process_s']:.1f} | "
                     f"{r['ratio_process']:.2f} | {r['ratio_run']:.2f} | {r['same_decisions']} |")
    lines += ["", "The graph's extra seconds, split: per round, what the round's timed parts "
              "(shared, which holds the fit, rollouts, method, expert) take longer than in "
              "process; the rest is start-up and shutdown:", "",
              "| seed | extra (s) | rounds | per round (s) | start-up and shutdown (s) |",
              "|---|---|---|---|---|"]
    lines += [f"| {r['seed']} | {r['overhead_s']:+.1f} | {r['rounds']} | "
              f"{r['round_overhead_s']:+.3f} | {r['startup_overhead_s']:+.1f} |" for r in rows]
    lines += ["", f"Mean ratio {result['mean_ratio_process']:.3f}; per round "
              f"{result['mean_round_overhead_s']:+.3f} s, start-up and shutdown "
              f"{result['mean_startup_overhead_s']:+.1f} s."]
    if args.baseline is not None:
        lines += ["", f"Baseline `{args.baseline}`, run interleaved with the rows above:", "",
                  "| seed | in-process (s) | graph (s) | ratio | same curves as above |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r['seed']} | {r['baseline_in_process_process_s']:.1f} | "
                  f"{r['baseline_graph_process_s']:.1f} | {r['baseline_ratio_process']:.2f} | "
                  f"{r['baseline_same_curve']} |" for r in rows]
    lines += ["", "Per round, mean over the seeds, graph vs in-process, seconds:", ""]
    for k in rows[0]["per_round_graph"]:
        graph_k = np.mean([r["per_round_graph"][k] for r in rows])
        local_k = np.mean([r["per_round_in_process"][k] for r in rows])
        lines.append(f"- {k}: {graph_k:.3f} vs {local_k:.3f} ({graph_k - local_k:+.3f})")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
