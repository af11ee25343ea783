"""How much one refit of the diffusion policy decides: validation success of the same
demonstrations fitted from several seeds, under each learner variant.

The demonstrations are the first ``--demos`` of run seed 0's D0 pool (``runner.sweep.d0_pool``,
the pool ``diseil sweep-d0`` uses); only the fit seed changes between fits, so the spread is
the learner's alone. Each fit is evaluated on the first ``--starts`` validation starts: the
learner is chosen from this table, so it never reads the held-out set.

A variant is a name and the settings it changes (``--set``'s KEY=VALUE spelling); the
shipped config is the variant with none. Variants run one after the other and each is
written as soon as its fits end, so a stopped run keeps what it finished and a rerun with
the same ``--out`` skips the variants already there.

    .venv/bin/python benchmarks/fit_variance.py --task door --demos 8 --fit-seeds 4 \
        --variant shipped --variant ema diffusion.ema_decay=0.999 [--starts 30] \
        [--out results/fit_variance_door]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from diseil_ros.acquisition.dataset import collect_demonstrations, fit_policy
from diseil_ros.acquisition.rollout import success_rate
from diseil_ros.config import RunConfig, load_config, with_overrides
from diseil_ros.policies import make_task_policy
from diseil_ros.policies.diffusion import DiffusionPolicy
from diseil_ros.runner.seeds import SeedStreams
from diseil_ros.runner.sweep import d0_pool
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import Task


def variant_settings(words: list[str]) -> tuple[str, dict[str, Any]]:
    """``[name, KEY=VALUE, ...]`` -> (name, the dotted overrides, values read as YAML)."""
    name, *pairs = words
    changes: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"variant {name}: settings are KEY=VALUE, got {pair!r}")
        changes[key] = yaml.safe_load(text)
    return name, changes


def fit_seed_spread(rates: list[float]) -> dict[str, float]:
    """Mean, standard error over fit seeds, and range of validation success."""
    values = np.asarray(rates, float)
    se = float(values.std(ddof=1) / np.sqrt(len(values))) if len(values) > 1 else float("nan")
    return {"mean": float(values.mean()), "se": se, "min": float(values.min()),
            "max": float(values.max())}


def measure(task: Task[Any], cfg: RunConfig, data: Any, validation: np.ndarray,
            fit_seeds: list[int], sampling_seeds: int = 1) -> list[dict[str, Any]]:
    """One row per fit seed: validation success with the fit's own sampling noise and, with
    ``sampling_seeds`` > 1, with the noise stream restarted from other seeds (the same
    network, other draws of its stochastic rollouts)."""
    rows = []
    for seed in fit_seeds:
        policy = make_task_policy(task, "state", cfg)
        start = time.perf_counter()
        eta, fit_seconds = fit_policy(policy, data, seed, cfg.flag.eta_quantile)
        obs, chunks = data.arrays(policy.targets)
        train_loss = float(np.mean(policy.loss(obs, chunks)))  # how well it fits D itself
        rates = [success_rate(task, policy, "state", validation)] if len(validation) else [0.0]
        for k in range(1, sampling_seeds):
            if not isinstance(policy, DiffusionPolicy):
                raise SystemExit("--sampling-seeds needs the diffusion policy (a robot task)")
            policy.reseed_sampling(10_000 * k + seed % 10_000)
            rates.append(success_rate(task, policy, "state", validation))
        rows.append({"fit_seed": seed, "success_rate": rates[0], "fit_seconds": fit_seconds,
                     "train_loss": train_loss, "eta": eta,
                     "seconds": time.perf_counter() - start,
                     **({"sampling_rates": rates} if sampling_seeds > 1 else {})})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def table(result: dict[str, Any]) -> str:
    lines = [f"Task {result['task']}, {result['demos']} demonstrations ({result['samples']} "
             f"samples), {result['validation_starts']} validation starts, commit "
             f"{result['commit']}.", "",
             "| variant | settings | validation SR per fit seed | mean ± s.e. | range | fit (s) | "
             "training loss per fit seed |", "|---|---|---|---|---|---|---|"]
    for name, v in result["variants"].items():
        s = v["spread"]
        settings = ", ".join(f"`{k}={val}`" for k, val in v["settings"].items()) or "shipped"
        rates = ", ".join(f"{100 * r['success_rate']:.0f}" if "sampling_rates" not in r else
                          "(" + " / ".join(f"{100 * x:.0f}" for x in r["sampling_rates"]) + ")"
                          for r in v["rows"])
        fit_s = np.mean([r["fit_seconds"] for r in v["rows"]])
        losses = ", ".join(f"{r['train_loss']:.4f}" if "train_loss" in r else "-" for r in v["rows"])
        lines.append(f"| {name} | {settings} | {rates} | {100 * s['mean']:.1f} ± "
                     f"{100 * s['se']:.1f} | {100 * s['min']:.0f}-{100 * s['max']:.0f} | "
                     f"{fit_s:.0f} | {losses} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="door")
    parser.add_argument("--demos", type=int, default=8)
    parser.add_argument("--fit-seeds", type=int, default=4)
    parser.add_argument("--variant", nargs="+", action="append", metavar="NAME [KEY=VALUE]",
                        help="a learner variant: its name and the settings it changes")
    parser.add_argument("--starts", type=int, default=30,
                        help="validation starts per fit (0: only the training loss)")
    parser.add_argument("--fit-seed-indices", type=int, nargs="+", default=None,
                        help="only these of the --fit-seeds (0-based), e.g. the best and worst")
    parser.add_argument("--sampling-seeds", type=int, default=1,
                        help="evaluations of each fit with its sampling noise restarted from "
                             "another seed (1: the fit's own noise only)")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    variants = [variant_settings(words) for words in args.variant or [["shipped"]]]
    task = make_task(args.task)
    data = collect_demonstrations(task, "state", d0_pool(task, 0, args.demos))
    validation = task.validation_configs()[:args.starts]
    fit_seeds = [SeedStreams(k).policy_seed(0) for k in range(args.fit_seeds)]  # k = 0: the sweep's
    if args.fit_seed_indices is not None:
        fit_seeds = [fit_seeds[k] for k in args.fit_seed_indices]
    out = Path(args.out or f"results/fit_variance_{args.task}")
    out.parent.mkdir(parents=True, exist_ok=True)
    path = out.with_suffix(".json")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    result: dict[str, Any] = {"task": args.task, "demos": args.demos,
                              "samples": int(sum(len(a) for a in data.actions)),
                              "validation_starts": args.starts, "fit_seeds": fit_seeds,
                              "sampling_seeds": args.sampling_seeds,
                              "commit": commit, "variants": {}}
    if path.exists():
        earlier = json.loads(path.read_text())
        if all(earlier.get(k, 1 if k == "sampling_seeds" else None) == result[k]
               for k in ("task", "demos", "validation_starts", "fit_seeds", "sampling_seeds")):
            result["variants"] = earlier.get("variants", {})
    for name, changes in variants:
        if name in result["variants"]:
            print(f"fit_variance: {name} already in {path}; skipped", flush=True)
            continue
        cfg = with_overrides(load_config(task=args.task), changes)
        rows = measure(task, cfg, data, validation, fit_seeds, args.sampling_seeds)
        result["variants"][name] = {"settings": changes, "rows": rows, "commit": commit,
                                    "spread": fit_seed_spread([r["success_rate"] for r in rows])}
        path.write_text(json.dumps(result, indent=2) + "\n")
        out.with_suffix(".md").write_text(table(result))
    print(table(result))


if __name__ == "__main__":
    main()
