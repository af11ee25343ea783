"""Push-T simulator speed on this machine: gym-pusht's own environment (control steps per
second, state only and with a 96x96 render every step), our batched task (the space
rebuilt from the state vector every step; state and image observations) and the push
planner (expert actions per second).

    .venv/bin/python benchmarks/pusht_speed.py [--steps 600] [--episodes 10]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from diseil_ros.tasks import make_task
from diseil_ros.tasks.pusht import make_pusht_env


def raw_rate(steps: int, render: bool) -> float:
    env = make_pusht_env()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(100, 412, 2))
        if render:
            env._render(visualize=False)
    return steps / (time.perf_counter() - start)


def task_rate(episodes: int, steps: int, kind: str | None) -> float:
    """Episode-steps per second of the batched task under random actions (observing
    ``kind`` every step, or nothing)."""
    task = make_task("pusht")
    state = task.reset(task.heldout_configs()[:episodes])
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        if kind is not None:
            task.observe(state, kind)
        state = task.step(state, rng.uniform(-0.6, 0.6, (episodes, 2)), ignore_horizon=True)
    return episodes * steps / (time.perf_counter() - start)


def expert_rate(episodes: int) -> dict[str, float]:
    task = make_task("pusht")
    state = task.reset(task.heldout_configs()[:episodes])
    actions, start = 0, time.perf_counter()
    while not state.done.all():
        live = int((~state.done).sum())
        state = task.step(state, task.expert_actions(state))
        actions += live
    return {"expert_actions_per_s": actions / (time.perf_counter() - start),
            "success": float(state.success.mean()), "mean_steps": float(state.t.mean())}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--out", default="results/pusht_speed")
    args = parser.parse_args()
    row = {"raw_state_steps_per_s": raw_rate(args.steps, False),
           "raw_render96_steps_per_s": raw_rate(args.steps, True),
           "task_steps_per_s": task_rate(args.episodes, args.steps // args.episodes, None),
           "task_state_obs_steps_per_s": task_rate(args.episodes, args.steps // args.episodes, "state"),
           "task_image_obs_steps_per_s": task_rate(args.episodes, args.steps // args.episodes, "image"),
           **expert_rate(args.episodes)}
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps(row, indent=2) + "\n")
    lines = ["| what | steps/s |", "|---|---|",
             f"| gym-pusht env, state | {row['raw_state_steps_per_s']:.0f} |",
             f"| gym-pusht env, 96x96 render each step | {row['raw_render96_steps_per_s']:.0f} |",
             f"| our batched task, no observation | {row['task_steps_per_s']:.0f} |",
             f"| our batched task, state observation | {row['task_state_obs_steps_per_s']:.0f} |",
             f"| our batched task, 96x96 image observation | {row['task_image_obs_steps_per_s']:.0f} |",
             f"| push-planner expert in the loop | {row['expert_actions_per_s']:.0f} |", "",
             f"Expert from {args.episodes} held-out starts: success {row['success']:.2f}, "
             f"{row['mean_steps']:.0f} steps on average."]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
