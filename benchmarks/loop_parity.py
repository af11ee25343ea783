"""The one round loop reproduces the committed results, in process and through the graph.

For each observation kind and seed it runs DISEIL at B = 20 (``--budget``) in process and
through the node graph, checks that the two summaries agree on every decision
(``core.records.decisions``), and, where a committed benchmark of the task exists
(``results/bench_<task>_<obs>/results.json``), compares each seed's final held-out success
with it.

    .venv/bin/python benchmarks/loop_parity.py [--task gridworld] [--seeds 0 1 2] [--obs state image]
        [--budget 20] [--set KEY=VALUE ...] [--out results/loop_parity]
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
    parser.add_argument("--task", default="gridworld")
    parser.add_argument("--budget", type=int, default=20)
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="a config override passed to both runs (repeatable)")
    parser.add_argument("--out", default="results/loop_parity")
    args = parser.parse_args()
    env = os.environ.copy()
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(150 + os.getpid() % 40))
    rows = []
    overrides = [arg for setting in args.settings for arg in ("--set", setting)]
    for obs in args.obs:
        bench = ROOT / f"results/bench_{args.task}_{obs}/results.json"
        key = f"{args.task}/{obs}/B{args.budget}"
        committed = json.loads(bench.read_text()) if bench.exists() else {}
        stats = committed.get(key, {}).get("methods", {}).get("diseil")
        finals = dict(zip(stats["seeds"], stats["per_seed_final"])) if stats else {}
        for seed in args.seeds:
            common = ["--task", args.task, "--obs", obs, "--method", "diseil", "--budget",
                      str(args.budget), "--seed", str(seed), *overrides]
            local = run(common + ["--in-process", "--no-progress"], env)
            graph = run(common, env)
            rows.append({"obs": obs, "seed": seed,
                         "committed_final": finals.get(seed),
                         "in_process_final": 100 * local["final_success_rate"],
                         "graph_final": 100 * graph["final_success_rate"],
                         "graph_same_decisions": decisions(graph) == decisions(local)})
            print(json.dumps(rows[-1]), flush=True)
    command = (f"python benchmarks/loop_parity.py --task {args.task} --seeds "
               f"{' '.join(map(str, args.seeds))} --obs {' '.join(args.obs)} --budget {args.budget}"
               + "".join(f" --set {setting}" for setting in args.settings))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"command": command, "runs": rows}, indent=2) + "\n")
    lines = [f"# The one round loop, in process and through the graph ({args.task}, DISEIL, "
             f"B = {args.budget})", "",
             f"Command: `{command}`", "",
             "| obs | seed | committed final SR | in-process final SR | graph final SR | graph = in-process |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['obs']} | {r['seed']} | "
              + ("-" if r["committed_final"] is None else f"{r['committed_final']:.1f}")
              + f" | {r['in_process_final']:.1f} | "
              f"{r['graph_final']:.1f} | {r['graph_same_decisions']} |" for r in rows]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
