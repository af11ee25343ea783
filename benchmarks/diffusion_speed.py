"""Diffusion policy cost on this machine (Lift): training time per refit and rollout
throughput, state and image observations.

It collects ``--demos`` scripted-expert demonstrations from the first held-out starts,
fits the diffusion policy from scratch (the per-refit cost, m = 1), then rolls the policy
out on ``--episodes`` other held-out starts in one batch (DDIM sampling and the per-step
loss batched over the live episodes) and reports episodes per minute and the success rate.

    .venv/bin/python benchmarks/diffusion_speed.py [--demos 8] [--episodes 10] [--obs state image]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from diseil_ros.config import DiffusionConfig
from diseil_ros.policies.diffusion import DiffusionPolicy, action_chunks
from diseil_ros.tasks import make_task


def collect(task, obs_kind: str, configs: np.ndarray, chunk: int):
    observations, chunks, steps = [], [], 0
    for config in configs:
        trajectory = task.expert_demonstration(task.reset(config[None, :]), obs_kind)
        observations.append(trajectory.observations)
        chunks.append(action_chunks(trajectory.actions, chunk))
        steps += trajectory.expert_steps
    return np.concatenate(observations), np.concatenate(chunks), steps


def rollout(task, policy: DiffusionPolicy, obs_kind: str, configs: np.ndarray):
    state = task.reset(configs)
    losses: list[float] = []
    while not state.done.all():
        live = np.flatnonzero(~state.done)
        actions, loss = policy.act(task.observe(state, obs_kind)[live], seed=int(state.t.max()))
        full = np.zeros((state.batch, task.action_dim))
        full[live] = actions
        losses.extend(loss.tolist())
        state = task.step(state, full)
    return float(state.success.mean()), float(np.mean(losses))


def setting(obs_kind: str, demos: int, episodes: int, cfg: DiffusionConfig) -> dict:
    task = make_task("lift", cameras=obs_kind == "image")
    heldout = task.heldout_configs()
    t0 = time.perf_counter()
    obs, chunks, steps = collect(task, obs_kind, heldout[:demos], cfg.chunk)
    collect_s = time.perf_counter() - t0
    policy = DiffusionPolicy(task.observation_shape(obs_kind), task.action_dim, cfg)
    report = policy.fit(obs, chunks, seed=0)
    t1 = time.perf_counter()
    success, mean_loss = rollout(task, policy, obs_kind, heldout[demos:demos + episodes])
    rollout_s = time.perf_counter() - t1
    return {"obs": obs_kind, "demos": demos, "samples": int(len(obs)), "expert_steps": steps,
            "collect_seconds": collect_s, "fit_seconds": report.seconds,
            "train_steps": cfg.train_steps, "rollout_episodes": episodes,
            "rollout_seconds": rollout_s, "episodes_per_minute": 60.0 * episodes / rollout_s,
            "rollout_success": success, "mean_rollout_loss": mean_loss,
            "mean_training_loss": float(report.training_losses.mean())}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--demos", type=int, default=8)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--obs", nargs="+", default=["state", "image"])
    parser.add_argument("--out", default="results/diffusion_speed")
    args = parser.parse_args()
    cfg = DiffusionConfig()
    rows = [setting(o, args.demos, args.episodes, cfg) for o in args.obs]
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps({"config": cfg.model_dump(), "rows": rows},
                                                   indent=2) + "\n")
    lines = ["| obs | demos (samples) | fit s per refit | rollout episodes / min | rollout SR |",
             "|---|---|---|---|---|"]
    lines += [f"| {r['obs']} | {r['demos']} ({r['samples']}) | {r['fit_seconds']:.1f} | "
              f"{r['episodes_per_minute']:.1f} | {r['rollout_success']:.2f} |" for r in rows]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
