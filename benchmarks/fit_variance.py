"""How much one refit of the diffusion policy decides: validation success of the same
demonstrations fitted from several seeds, under each learning-rate schedule.

The demonstrations are the first ``--demos`` of run seed 0's D0 pool (``runner.sweep.d0_pool``,
the pool ``diseil sweep-d0`` uses); only the fit seed changes between fits, so the spread is
the learner's alone. Each fit is evaluated on the first ``--starts`` validation starts: the
learner is chosen from this table, so it never reads the held-out set.

    .venv/bin/python benchmarks/fit_variance.py --task door --demos 8 --fit-seeds 4 \
        [--schedules constant cosine] [--starts 30] [--out results/fit_variance_door]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from diseil_ros.config import load_config
from diseil_ros.policies import make_task_policy
from diseil_ros.acquisition.dataset import collect_demonstrations, fit_policy
from diseil_ros.acquisition.rollout import success_rate
from diseil_ros.runner.seeds import SeedStreams
from diseil_ros.runner.sweep import d0_pool
from diseil_ros.tasks import make_task


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="door")
    parser.add_argument("--demos", type=int, default=8)
    parser.add_argument("--fit-seeds", type=int, default=4)
    parser.add_argument("--schedules", nargs="+", default=["constant", "cosine"])
    parser.add_argument("--starts", type=int, default=30, help="validation starts per fit")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    task = make_task(args.task)
    data = collect_demonstrations(task, "state", d0_pool(task, 0, args.demos))
    validation = task.validation_configs()[:args.starts]
    fit_seeds = [SeedStreams(k).policy_seed(0) for k in range(args.fit_seeds)]  # k = 0: the sweep's
    rows = []
    for schedule in args.schedules:
        cfg = load_config(task=args.task, overrides={"diffusion": {"lr_schedule": schedule}})
        for seed in fit_seeds:
            policy = make_task_policy(task, "state", cfg)
            start = time.perf_counter()
            _, fit_seconds = fit_policy(policy, data, seed, cfg.flag.eta_quantile)
            rate = success_rate(task, policy, "state", validation)
            rows.append({"schedule": schedule, "fit_seed": seed, "success_rate": rate,
                         "fit_seconds": fit_seconds, "seconds": time.perf_counter() - start})
            print(json.dumps(rows[-1]), flush=True)
    summary = {s: {"rates": [r["success_rate"] for r in rows if r["schedule"] == s]}
               for s in args.schedules}
    for s in summary.values():
        s.update(mean=float(np.mean(s["rates"])), min=float(np.min(s["rates"])),
                 max=float(np.max(s["rates"])))
    out = Path(args.out or f"results/fit_variance_{args.task}")
    out.with_suffix(".json").write_text(json.dumps(
        {"task": args.task, "demos": args.demos, "samples": int(sum(len(a) for a in data.actions)),
         "validation_starts": args.starts, "rows": rows, "summary": summary}, indent=2) + "\n")
    lines = ["| schedule | validation SR per fit seed | mean | range |", "|---|---|---|---|"]
    lines += [f"| {name} | {', '.join(f'{100 * r:.0f}' for r in s['rates'])} | "
              f"{100 * s['mean']:.1f} | {100 * s['min']:.0f}-{100 * s['max']:.0f} |"
              for name, s in summary.items()]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
