"""The one round loop reproduces the committed GridWorld results.

For each observation kind and seed it runs DISEIL at B = 20 in process and through the node
graph, checks that the two summaries agree on every decision (``core.records.decisions``),
and compares each seed's final held-out success with the committed benchmark's
(``results/bench_gridworld_<obs>/results.json``, made before the loop was written once).

    .venv/bin/python benchmarks/loop_parity.py [--seeds 0 1 2] [--obs state image]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from diseil_ros.core.records import decisions

ROOT = Path(__file__).resolve().parents[1]


def run(args: list[str], env: dict[str, str]) -> dict:
    out = Path(tempfile.mkdtemp(prefix="diseil-parity-")) / "run"
    subprocess.run([sys.executable, "-m", "diseil_ros.cli", "run", *args, "--out", str(out)],
                   env=env, check=True, capture_output=True, text=True)
    return json.loads((out / "summary.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--obs", nargs="+", default=["state", "image"])
    parser.add_argument("--out", default="results/loop_parity")
    args = parser.parse_args()
    env = os.environ.copy()
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(150 + os.getpid() % 40))
    rows = []
    for obs in args.obs:
        committed = json.loads((ROOT / f"results/bench_gridworld_{obs}/results.json").read_text())
        stats = committed[f"gridworld/{obs}/B20"]["methods"]["diseil"]
        finals = dict(zip(stats["seeds"], stats["per_seed_final"]))
        for seed in args.seeds:
            common = ["--task", "gridworld", "--obs", obs, "--method", "diseil", "--budget", "20",
                      "--seed", str(seed)]
            local = run(common + ["--in-process", "--no-progress"], env)
            graph = run(common, env)
            rows.append({"obs": obs, "seed": seed,
                         "committed_final": finals[seed],
                         "in_process_final": 100 * local["final_success_rate"],
                         "graph_final": 100 * graph["final_success_rate"],
                         "graph_same_decisions": decisions(graph) == decisions(local)})
            print(json.dumps(rows[-1]), flush=True)
    command = (f"python benchmarks/loop_parity.py --seeds {' '.join(map(str, args.seeds))} "
               f"--obs {' '.join(args.obs)}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"command": command, "runs": rows}, indent=2) + "\n")
    lines = ["# The one round loop against the committed GridWorld results (DISEIL, B = 20)", "",
             f"Command: `{command}`", "",
             "| obs | seed | committed final SR | in-process final SR | graph final SR | graph = in-process |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['obs']} | {r['seed']} | {r['committed_final']:.1f} | {r['in_process_final']:.1f} | "
              f"{r['graph_final']:.1f} | {r['graph_same_decisions']} |" for r in rows]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
