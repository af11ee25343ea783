"""The GridWorld learner's data-scaling curve on the validation set: behaviour cloning on
|D| random demonstrations (collection resets of seeds 0..S-1), with and without the
symmetric copies, for state and image observations. The held-out set is not touched.

    .venv/bin/python benchmarks/bc_scaling.py [--seeds 3] [--sizes 20,40,60,120]
        [--train-steps 400,1000] [--steps-per-sample 0] [--augment 0,1] [--obs state,image]
        [--jobs 2]
        [--out results/bc_scaling_gridworld_validation.json]
"""
from __future__ import annotations

import argparse
import itertools
import json
import platform
import time
from pathlib import Path

import numpy as np

from diseil_ros.config import load_config
from diseil_ros.runner.sweep import sweep_d0


def csv(kind):
    return lambda text: [kind(v) for v in text.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--sizes", type=csv(int), default=[20, 40, 60, 120])
    parser.add_argument("--train-steps", type=csv(int), default=[400, 1000])
    parser.add_argument("--steps-per-sample", type=csv(float), default=[0.0],
                        help="0: train_steps fixed; else the schedule that scales with D, "
                             "from train_steps up to --max-train-steps")
    parser.add_argument("--max-train-steps", type=int, default=2000)
    parser.add_argument("--augment", type=csv(int), default=[0, 1])
    parser.add_argument("--obs", type=csv(str), default=["state", "image"])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("results/bc_scaling_gridworld_validation.json"))
    args = parser.parse_args()
    rows = []
    for obs in args.obs:
        for steps, per_sample, augment in itertools.product(
                args.train_steps, args.steps_per_sample, map(bool, args.augment)):
            cfg = load_config(overrides={"obs": obs, "policy": {
                "train_steps": steps, "augment_symmetries": augment,
                "steps_per_sample": per_sample, "max_train_steps": args.max_train_steps}})
            start = time.perf_counter()
            result = sweep_d0(cfg, tuple(args.sizes), seeds=args.seeds, jobs=args.jobs)
            per_seed = np.asarray(result.per_seed) * 100
            se = per_seed.std(axis=0, ddof=1) / np.sqrt(len(per_seed)) if len(per_seed) > 1 \
                else np.zeros(len(result.sizes))
            rows.append({"obs": obs, "train_steps": steps, "steps_per_sample": per_sample,
                         "max_train_steps": args.max_train_steps,
                         "augment_symmetries": augment,
                         "sizes": result.sizes, "mean": per_seed.mean(axis=0).round(2).tolist(),
                         "se": se.round(2).tolist(), "per_seed": per_seed.round(1).tolist(),
                         "seconds": round(time.perf_counter() - start, 1)})
            print(json.dumps(rows[-1]), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "what": "behaviour cloning on |D| random GridWorld demonstrations, success on the "
                "200 validation layouts (never the held-out set), mean and s.e. over seeds",
        "command": "benchmarks/bc_scaling.py " + " ".join(
            f"--{k.replace('_', '-')} {','.join(map(str, v)) if isinstance(v, list) else v}"
            for k, v in vars(args).items()),
        "machine": f"{platform.machine()}, {platform.python_version()}",
        "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
