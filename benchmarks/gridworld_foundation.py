"""GridWorld foundation benchmark: DISEIL at B = 20 over 9 seeds, state and image.

Writes results/gridworld_foundation.json and results/gridworld_foundation.md: initial and
final held-out success (mean +- standard error), the success curves, and the speed figures
(wall time per run, DISEIL-specific seconds per round, shared fit + evaluation seconds).

    .venv/bin/python benchmarks/gridworld_foundation.py [--seeds 9] [--budget 20] [--jobs 2]
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from diseil_ros.config import load_config
from diseil_ros.runner.in_process import run_in_process
from diseil_ros.runner.summary import write_summary

PAPER = {"state": (48.9, 92.4), "image": (47.0, 91.3)}


def _one(args: tuple[str, int, int, str]) -> dict:
    obs, seed, budget, out = args
    cfg = load_config(overrides={"obs": obs, "seed": seed, "budget": budget})
    summary = run_in_process(cfg, progress=False)
    write_summary(summary, Path(out) / f"{obs}-s{seed}")
    return summary.model_dump(mode="json")


def mean_se(values: list[float]) -> tuple[float, float]:
    arr = np.asarray(values, float)
    se = float(arr.std(ddof=1) / np.sqrt(len(arr))) if len(arr) > 1 else 0.0
    return float(arr.mean()), se


def aggregate(obs: str, runs: list[dict]) -> dict:
    per_round = [r for s in runs for r in s["rounds"]]
    method = [r["timings"]["method_seconds"] for r in per_round]
    shared = [r["timings"]["shared_seconds"] for r in per_round]
    rollout = [r["timings"]["rollout_seconds"] for r in per_round]
    init = mean_se([100 * s["initial_success_rate"] for s in runs])
    final = mean_se([100 * s["final_success_rate"] for s in runs])
    curves = np.array([s["success_curve"] for s in runs]) * 100
    kinds = [r["prescription_kind"] for r in per_round]
    return {
        "obs": obs, "seeds": [s["seed"] for s in runs],
        "initial_sr": {"mean": init[0], "se": init[1]},
        "final_sr": {"mean": final[0], "se": final[1]},
        "per_seed_initial": [s["initial_success_rate"] for s in runs],
        "per_seed_final": [s["final_success_rate"] for s in runs],
        "mean_curve": curves.mean(axis=0).tolist(),
        "se_curve": (curves.std(axis=0, ddof=1) / np.sqrt(len(runs))).tolist() if len(runs) > 1 else [],
        "paper": {"initial": PAPER[obs][0], "final": PAPER[obs][1]},
        "wall_seconds_per_run": {"mean": float(np.mean([s["wall_seconds"] for s in runs])),
                                 "max": float(np.max([s["wall_seconds"] for s in runs]))},
        "diseil_seconds_per_round": {"mean": float(np.mean(method)), "max": float(np.max(method))},
        "screening_rollout_seconds_per_round": {"mean": float(np.mean(rollout))},
        "shared_seconds_per_round": {"mean": float(np.mean(shared))},
        "failures_per_round": float(np.mean([r["n_failures"] for r in per_round])),
        "clustered_share": float(np.mean([r["clustered"] for r in per_round])),
        "prescription_kinds": {k: kinds.count(k) for k in sorted(set(kinds))},
        "rejected_attempts": int(sum(len(r["rejected"]) for r in per_round)),
        "goodness": mean_se([r["goodness"] for r in per_round]),
        "stopped_early": [s["stopped_early"] for s in runs if s["stopped_early"]],
    }


def markdown(results: dict) -> str:
    lines = [
        f"# GridWorld foundation benchmark (B = {results['budget']}, {results['n_seeds']} seeds)",
        "",
        f"Command: `{results['command']}`  ",
        f"Machine: {results['machine']}; {results['jobs']} parallel processes; "
        f"total wall time {results['total_wall_seconds']:.0f} s.",
        "",
        "| Obs | Init SR (ours) | Final SR (ours) | Init SR (paper) | Final SR (paper) | s/run (mean, max) | DISEIL s/round (mean, max) | shared s/round |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for obs, agg in results["settings"].items():
        lines.append(
            f"| {obs} | {agg['initial_sr']['mean']:.1f} ± {agg['initial_sr']['se']:.1f} "
            f"| {agg['final_sr']['mean']:.1f} ± {agg['final_sr']['se']:.1f} "
            f"| {agg['paper']['initial']} | {agg['paper']['final']} "
            f"| {agg['wall_seconds_per_run']['mean']:.1f}, {agg['wall_seconds_per_run']['max']:.1f} "
            f"| {agg['diseil_seconds_per_round']['mean']:.4f}, {agg['diseil_seconds_per_round']['max']:.4f} "
            f"| {agg['shared_seconds_per_round']['mean']:.2f} |")
    lines += ["", "Success rates are held-out success in percent (200 fixed held-out layouts), "
              "mean ± standard error over seeds. DISEIL s/round is flagging, descriptors, "
              "partition, prioritisation and prescription (with its solvability screen); "
              "the screening rollouts of the 60 fresh resets are reported separately in the JSON.", ""]
    for obs, agg in results["settings"].items():
        lines.append(f"- {obs}: {agg['failures_per_round']:.1f} failures per round, clustered in "
                     f"{100 * agg['clustered_share']:.0f} % of rounds, prescriptions "
                     f"{agg['prescription_kinds']}, {agg['rejected_attempts']} rejected attempts.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=9)
    parser.add_argument("--budget", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--obs", nargs="+", default=["state", "image"])
    parser.add_argument("--runs-dir", default="bags/benchmark-foundation")
    parser.add_argument("--out", default="results/gridworld_foundation")
    args = parser.parse_args()
    t0 = time.perf_counter()
    jobs = [(obs, seed, args.budget, args.runs_dir) for obs in args.obs for seed in range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        summaries = list(pool.map(_one, jobs))
    total = time.perf_counter() - t0
    results = {
        "command": "python benchmarks/gridworld_foundation.py "
                   f"--seeds {args.seeds} --budget {args.budget} --jobs {args.jobs}",
        "machine": f"{platform.machine()}, {__import__('os').cpu_count()} cores, Python {platform.python_version()}",
        "budget": args.budget, "n_seeds": args.seeds, "jobs": args.jobs,
        "total_wall_seconds": total,
        "settings": {obs: aggregate(obs, [s for s in summaries if s["obs"] == obs]) for obs in args.obs},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(results, indent=2) + "\n")
    out.with_suffix(".md").write_text(markdown(results))
    print(markdown(results))


if __name__ == "__main__":
    main()
