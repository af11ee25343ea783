"""What recording each round's trajectories costs: bag size and write time per round, with
and without the flagged failures' step trajectories (states and actions) in the bag, on
runs recorded in process (the same bags a graph run writes).

    .venv/bin/python benchmarks/bag_cost.py [--tasks gridworld,lift] [--out results/bag_cost]

The write time is the recorder's whole bag write (serializing every message, the MCAP
write, moving the bag into place); the round time is its wall time between bags.
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any
from unittest import mock

from diseil_ros.config import load_config
from diseil_ros.recording import encode
from diseil_ros.run import in_process as in_process_run

SETTINGS: dict[str, dict[str, Any]] = {
    # shipped settings, a short budget
    "gridworld": {"obs": "state", "budget": 5},
    # a quarter of the shipped train steps: a shorter round, so a larger recording share
    "lift": {"obs": "state", "budget": 2, "policy": {"train_steps": 1250}},
}


def measure(task: str, trajectories: bool) -> dict[str, Any]:
    cfg = load_config(task=task, overrides=SETTINGS[task])
    recorders: list[Any] = []
    original = in_process_run.RoundRecorder

    def keep(*args: Any, **kwargs: Any) -> Any:
        recorders.append(original(*args, **kwargs))
        return recorders[-1]

    with tempfile.TemporaryDirectory() as tmp, \
            mock.patch.object(in_process_run, "RoundRecorder", keep), \
            mock.patch.object(encode, "trajectory_fields",
                              encode.trajectory_fields if trajectories else lambda f: {}):
        t0 = time.perf_counter()
        summary = in_process_run.run_in_process_recorded(cfg, Path(tmp) / "run",
                                                         progress=False).model_dump(mode="json")
        wall = time.perf_counter() - t0
        bags = sorted((Path(tmp) / "run").glob("round_*"))
        sizes = {int(b.name[6:]): sum(f.stat().st_size for f in b.iterdir()) for b in bags}
    writes = recorders[0].bag_seconds
    rounds = [r for r in sizes if r > 0]
    round_seconds = [r["timings"]["shared_seconds"] + r["timings"]["expert_seconds"]
                     + r["timings"]["rollout_seconds"] + r["timings"]["method_seconds"]
                     for r in summary["rounds"]]
    return {"task": task, "trajectories": trajectories, "settings": SETTINGS[task],
            "rounds": len(rounds), "wall_seconds": wall,
            "failures_per_round": statistics.mean(r["n_failures"] or 0 for r in summary["rounds"]),
            "bag_bytes_per_round": statistics.mean(sizes[r] for r in rounds),
            "round0_bag_bytes": sizes.get(0, 0),
            "write_seconds_per_round": statistics.mean(writes[r] for r in rounds),
            "round_seconds": statistics.mean(round_seconds),
            "write_share": statistics.mean(writes[r] for r in rounds) / statistics.mean(round_seconds)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default="gridworld,lift")
    parser.add_argument("--out", type=Path, default=Path("results/bag_cost"))
    args = parser.parse_args()
    rows = [measure(t, traj) for t in args.tasks.split(",") for traj in (False, True)]
    args.out.with_suffix(".json").write_text(json.dumps(rows, indent=2) + "\n")
    lines = ["| Task | Trajectories | Rounds | Failures/round | Bag/round (KiB) | "
             "Write/round (ms) | Round (s) | Write share |", "|" + "---|" * 8]
    for r in rows:
        lines.append(f"| {r['task']} | {'yes' if r['trajectories'] else 'no'} | {r['rounds']} | "
                     f"{r['failures_per_round']:.1f} | {r['bag_bytes_per_round'] / 1024:.0f} | "
                     f"{r['write_seconds_per_round'] * 1000:.1f} | {r['round_seconds']:.2f} | "
                     f"{100 * r['write_share']:.2f} % |")
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
