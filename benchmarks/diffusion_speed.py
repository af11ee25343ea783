"""Diffusion policy cost on this machine (Lift, or ``--task``): training time per refit and
rollout throughput, state and image observations.

It collects ``--demos`` scripted-expert demonstrations from the first held-out starts,
fits the diffusion policy from scratch (the per-refit cost, m = 1), then rolls the policy
out on ``--episodes`` other held-out starts in one batch twice: with the per-step loss
(DDIM sampling and the loss batched over the live episodes, as a screening rollout) and
with actions only (as the held-out evaluation and the solvability screen), and reports
episodes per minute and the success rate of each.

    .venv/bin/python benchmarks/diffusion_speed.py [--task lift] [--demos 8] [--episodes 10] [--obs state image]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from diseil_ros.config import DiffusionConfig
from diseil_ros.policies.diffusion import DiffusionPolicy, action_chunks
from diseil_ros.acquisition.rollout import rollout_configs, run_to_outcome
from diseil_ros.tasks import make_task


def collect(task, obs_kind: str, configs: np.ndarray, chunk: int):
    observations, chunks, steps = [], [], 0
    for config in configs:
        trajectory = task.expert_demonstration(task.reset(config[None, :]), obs_kind)
        observations.append(trajectory.observations)
        chunks.append(action_chunks(trajectory.actions, chunk))
        steps += trajectory.expert_steps
    return np.concatenate(observations), np.concatenate(chunks), steps


def setting(task_name: str, obs_kind: str, demos: int, episodes: int, cfg: DiffusionConfig) -> dict:
    task = make_task(task_name, cameras=obs_kind == "image")
    heldout = task.heldout_configs()
    t0 = time.perf_counter()
    obs, chunks, steps = collect(task, obs_kind, heldout[:demos], cfg.chunk)
    collect_s = time.perf_counter() - t0
    policy = DiffusionPolicy(task.observation_shape(obs_kind), task.action_dim, cfg)
    report = policy.fit(obs, chunks, seed=0)
    starts = heldout[demos:demos + episodes]
    t1 = time.perf_counter()
    screened = rollout_configs(task, policy, obs_kind, starts)  # as a screening rollout
    rollout_s = time.perf_counter() - t1
    success = float(np.mean([e.success for e in screened]))
    mean_loss = float(np.mean(np.concatenate([e.losses for e in screened])))
    t2 = time.perf_counter()
    outcome_success = float(run_to_outcome(task, policy, obs_kind, task.reset(starts)).mean())
    outcome_s = time.perf_counter() - t2
    return {"obs": obs_kind, "demos": demos, "samples": int(len(obs)), "expert_steps": steps,
            "collect_seconds": collect_s, "fit_seconds": report.seconds,
            "train_steps": cfg.train_steps, "rollout_episodes": episodes,
            "rollout_seconds": rollout_s, "episodes_per_minute": 60.0 * episodes / rollout_s,
            "rollout_success": success, "mean_rollout_loss": mean_loss,
            "outcome_only_seconds": outcome_s,
            "outcome_only_episodes_per_minute": 60.0 * episodes / outcome_s,
            "outcome_only_success": outcome_success,
            "mean_training_loss": float(report.training_losses.mean())}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="lift")
    parser.add_argument("--demos", type=int, default=8)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--obs", nargs="+", default=["state", "image"])
    parser.add_argument("--out", default=None,
                        help="results/diffusion_speed (Lift) or results/diffusion_speed_<task>")
    args = parser.parse_args()
    cfg = DiffusionConfig()
    rows = [setting(args.task, o, args.demos, args.episodes, cfg) for o in args.obs]
    if args.out is None:
        args.out = "results/diffusion_speed" + ("" if args.task == "lift" else f"_{args.task}")
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps({"config": cfg.model_dump(), "rows": rows},
                                                   indent=2) + "\n")
    lines = ["| obs | demos (samples) | fit s per refit | episodes / min with per-step loss "
             "| episodes / min, actions only | SR (loss run, actions-only run) |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['obs']} | {r['demos']} ({r['samples']}) | {r['fit_seconds']:.1f} | "
              f"{r['episodes_per_minute']:.1f} | {r['outcome_only_episodes_per_minute']:.1f} | "
              f"{r['rollout_success']:.2f}, {r['outcome_only_success']:.2f} |" for r in rows]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
