"""Simulator speed per robot task on this machine: control steps per second without a
camera and with one 84x84 camera rendered every step (the fast render settings of
diseil_ros.tasks.robot), plus our batched Lift task's own stepping rate (state swapping,
expert in the loop).

    .venv/bin/python benchmarks/robosuite_speed.py [--steps 300]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from diseil_ros.tasks.robot import CAMERA, IMAGE_SIZE, add_render_context, make_robosuite_env

TASKS = {"lift": "Lift", "door": "Door", "wipe": "Wipe"}


def raw_rate(env_name: str, steps: int, camera: bool) -> float:
    env = make_robosuite_env(env_name, horizon=10 * steps)
    if camera:
        add_render_context(env)  # this thread renders
    rng = np.random.default_rng(0)
    for _ in range(10):  # warm up (numba, the renderer)
        env.step(rng.uniform(-1, 1, env.action_dim) * 0.2)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, env.action_dim) * 0.2)
        if camera:
            env.sim.render(camera_name=CAMERA, width=IMAGE_SIZE, height=IMAGE_SIZE)
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def lift_task_rate(episodes: int = 10) -> dict[str, float]:
    from diseil_ros.tasks import make_task

    task = make_task("lift")
    state = task.reset(task.heldout_configs()[:episodes])
    steps, start = 0, time.perf_counter()
    while not state.done.all():
        live = int((~state.done).sum())
        state = task.step(state, task.expert_actions(state))
        steps += live
    return {"episode_steps_per_s": steps / (time.perf_counter() - start),
            "success": float(state.success.mean())}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--out", default="results/robosuite_speed")
    args = parser.parse_args()
    rows = [{"task": task, "no_camera_steps_per_s": raw_rate(name, args.steps, False),
             "camera_84_steps_per_s": raw_rate(name, args.steps, True)}
            for task, name in TASKS.items()]
    batched = lift_task_rate()
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps({"raw": rows, "lift_task": batched}, indent=2) + "\n")
    lines = ["| task | steps/s, no camera | steps/s, one 84x84 camera |", "|---|---|---|"]
    lines += [f"| {r['task']} | {r['no_camera_steps_per_s']:.0f} | {r['camera_84_steps_per_s']:.0f} |"
              for r in rows]
    lines.append("")
    lines.append(f"Batched Lift task (10 episodes, scripted expert, state swapping): "
                 f"{batched['episode_steps_per_s']:.0f} episode-steps/s, success {batched['success']:.2f}")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
