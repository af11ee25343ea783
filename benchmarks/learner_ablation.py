"""What each learner setting buys: behaviour cloning on one D0 pool per seed under several
named config variants, each measured on its own training data and on the validation set
(never the held-out one).

The pool is the one ``diseil sweep-d0`` draws for run seed s (its first ``--demos``), so a
variant's row is comparable with the sweep's. Per variant and seed: the training action
error (``runner.sweep.action_error``: for Push-T, the share of training states whose
commanded direction is more than 45 degrees off the expert's), success from up to 20
training starts, validation success, and the fit's seconds. Demonstrations are cached
under ``--cache`` keyed by the task's store and expert sources, since the expert costs
minutes per pool.

    .venv/bin/python benchmarks/learner_ablation.py --task pusht --demos 20 --seeds 0,1 \\
        --variant shipped= --variant relative=diffusion.relative_actions=true,diffusion.normalize_actions=true \\
        [--validation 100] [--out results/learner_ablation_pusht]
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np
import yaml

from diseil_ros.acquisition.dataset import Dataset, collect_demonstrations, fit_policy
from diseil_ros.acquisition.rollout import success_rate
from diseil_ros.config import load_config, with_overrides
from diseil_ros.paths import config_dir
from diseil_ros.policies import make_task_policy
from diseil_ros.runner.seeds import SeedStreams
from diseil_ros.runner.sweep import TRAINING_STARTS, d0_pool, training_fit
from diseil_ros.tasks import make_task

ROOT = Path(__file__).resolve().parents[1]


def parse_variant(text: str) -> tuple[str, dict[str, object]]:
    name, _, rest = text.partition("=")
    changes = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        changes[key] = yaml.safe_load(value)
    return name, changes


def pool_of(task, obs: str, seed: int, demos: int, cache: Path) -> tuple[Dataset, np.ndarray]:
    sources = [config_dir() / "constraints" / f"{task.name}.json",
               ROOT / "diseil_ros" / "tasks" / "pusht_expert.py", ROOT / "diseil_ros" / "tasks" / "pusht.py"]
    key = hashlib.sha256(b"".join(p.read_bytes() for p in sources if p.is_file())).hexdigest()[:12]
    configs = d0_pool(task, seed, demos)
    path = cache / f"{task.name}_{obs}_seed{seed}_{demos}_{key}.npz"
    if path.is_file():
        saved = np.load(path)
        n = int(saved["n"])
        return Dataset([saved[f"o{i}"] for i in range(n)], [saved[f"a{i}"] for i in range(n)]), configs
    data = collect_demonstrations(task, obs, configs)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, n=len(data), **{f"o{i}": o for i, o in enumerate(data.observations)},
             **{f"a{i}": a for i, a in enumerate(data.actions)})
    return data, configs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="pusht")
    parser.add_argument("--obs", default="state")
    parser.add_argument("--demos", type=int, default=20)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--validation", type=int, default=100)
    parser.add_argument("--variant", action="append", default=[],
                        help="NAME=KEY=VALUE,KEY=VALUE (repeatable; NAME= is the shipped config)")
    parser.add_argument("--cache", type=Path, default=ROOT / "bags" / "demo_cache")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    task = make_task(args.task)
    base = load_config(task=args.task, overrides={"obs": args.obs})
    validation = task.validation_configs()[:args.validation]
    rows = []
    for seed in [int(s) for s in args.seeds.split(",")]:
        data, configs = pool_of(task, args.obs, seed, args.demos, args.cache)
        for name, changes in map(parse_variant, args.variant or ["shipped="]):
            cfg = with_overrides(base, changes)
            policy = make_task_policy(task, args.obs, cfg)
            clock = time.perf_counter()
            _, fit_seconds = fit_policy(policy, data, SeedStreams(seed).policy_seed(0),
                                        cfg.flag.eta_quantile)
            error, train_sr = training_fit(task, policy, args.obs, data,
                                           configs[:min(args.demos, TRAINING_STARTS)])
            rows.append({"variant": name, "changes": changes, "seed": seed, "demos": args.demos,
                         "samples": data.samples, "training_action_error": error,
                         "training_success": train_sr,
                         "validation_success": success_rate(task, policy, args.obs, validation),
                         "fit_seconds": fit_seconds, "seconds": time.perf_counter() - clock})
            print(json.dumps(rows[-1]), flush=True)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "rows.json").write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
