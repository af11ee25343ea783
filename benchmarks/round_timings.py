"""Wall time per round of a bench directory, split into what every method pays (the refit
and the held-out evaluation) and what the acquisition method itself costs (its rollouts
over fresh resets, and its own computation: flagging, partition, prescription with the
solvability screen for DISEIL; gate models and thresholds for the gated baselines), plus
the expert's demonstration.

    .venv/bin/python benchmarks/round_timings.py results/bench_lift_state
"""
from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

PARTS = {"shared_seconds": "shared: fit + held-out eval", "fit_seconds": "of which fit",
         "rollout_seconds": "method: rollouts", "method_seconds": "method: own computation",
         "expert_seconds": "expert demonstration"}


def timings(bench_dir: Path) -> dict[str, dict[str, float]]:
    per_method: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for path in sorted((bench_dir / "runs").glob("*/summary.json")):
        summary = json.loads(path.read_text())
        rows = per_method[summary["method"]]
        for r in summary["rounds"]:
            for key in PARTS:
                rows[key].append(float(r["timings"].get(key, 0.0)))
        rows["run_minutes"].append(summary["wall_seconds"] / 60)
    return {m: {k: float(np.mean(v)) for k, v in rows.items()} for m, rows in per_method.items()}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("bench_dir", type=Path)
    args = parser.parse_args()
    table = timings(args.bench_dir)
    (args.bench_dir / "timings.json").write_text(json.dumps(table, indent=2) + "\n")
    head = "| method | " + " | ".join(PARTS.values()) + " | round total | run (min) |"
    lines = [head, "|" + "---|" * (len(PARTS) + 3)]
    for method, t in sorted(table.items()):
        total = t["shared_seconds"] + t["rollout_seconds"] + t["method_seconds"] + t["expert_seconds"]
        cells = " | ".join(f"{t[k]:.1f}" for k in PARTS)
        lines.append(f"| {method} | {cells} | {total:.1f} | {t['run_minutes']:.1f} |")
    text = "Mean seconds per round (over every round of every seed).\n\n" + "\n".join(lines) + "\n"
    (args.bench_dir / "timings.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
