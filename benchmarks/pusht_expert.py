"""The Push-T expert, measured for success and for how imitable it is, per task variant.

Success: from the first N held-out starts and from M anchored takeovers (``evaluate_expert``),
with the distribution of the expert's episode lengths (which sets the horizon). Imitability,
from demonstrations on collection starts (never the held-out or validation ones):

- travel share: the steps on which the pusher is not touching the T (its centre more than
  its radius + 2 px from the outline) before or after the step;
- push length: consecutive touching steps, and pushes per demonstration;
- nearest-neighbour direction error: for every state of one demonstration, the action of
  the nearest state (Euclidean, in the policy's state observation) in the *other*
  demonstrations; the share of states where the two commanded directions (target minus
  pusher) differ by more than 45 degrees. A policy fitted to these demonstrations can at
  best interpolate between neighbours, so this is a floor on its own direction error.

    .venv/bin/python benchmarks/pusht_expert.py --task pusht [--heldout 100] [--takeovers 50] [--demos 40]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from diseil_ros.runner.expert_eval import perturbed_anchors
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import drive
from diseil_ros.tasks.pusht import ARENA_CENTRE
from diseil_ros.tasks.pusht_expert import OUTLINE, PUSHER_RADIUS, to_world

RESULTS = Path(__file__).resolve().parents[1] / "results"


def touching(sim: np.ndarray) -> bool:
    import shapely.geometry as sg

    tee = sg.Polygon(to_world(sim[4:7], OUTLINE))
    return bool(tee.distance(sg.Point(*sim[:2])) < PUSHER_RADIUS + 2.0)


def episodes(task, state) -> tuple[object, list[dict[str, list]]]:
    """The expert from ``state`` to the end, one record per episode: its states
    (observations, simulator vectors) and actions."""
    records = [{"obs": [], "sim": [], "act": []} for _ in range(state.batch)]

    def controller(s, live):
        actions = task.expert_actions(s)[live]
        obs = task.observe(s, "state")
        for k, i in enumerate(live):
            records[i]["obs"].append(obs[i])
            records[i]["sim"].append(s.sim[i].copy())
            records[i]["act"].append(actions[k])
        return actions

    start_t = state.t.copy()
    state = drive(task, state, controller, expert=True, max_steps=task.horizon)
    for i, r in enumerate(records):
        r["steps"] = int(state.t[i] - start_t[i])
        r["success"] = bool(state.success[i])
        r["final_sim"] = state.sim[i].copy()
    return state, records


def imitability(records: list[dict]) -> dict[str, float]:
    travel, pushes = [], []
    for r in records:
        contact = [touching(s) for s in [*r["sim"], r["final_sim"]]]
        step_contact = [a or b for a, b in zip(contact[:-1], contact[1:])]
        travel.extend(not c for c in step_contact)
        run = 0
        for c in [*step_contact, False]:
            if c:
                run += 1
            elif run:
                pushes.append(run)
                run = 0
    obs = [np.asarray(r["obs"]) for r in records]
    direction = [np.asarray(r["act"]) * ARENA_CENTRE + ARENA_CENTRE - np.asarray(r["sim"])[:, :2]
                 for r in records]
    wrong, total = 0, 0
    for i in range(len(records)):
        others = [j for j in range(len(records)) if j != i]
        pool_obs = np.concatenate([obs[j] for j in others])
        pool_dir = np.concatenate([direction[j] for j in others])
        nearest = np.argmin(((obs[i][:, None, :] - pool_obs[None]) ** 2).sum(2), axis=1)
        a, b = direction[i], pool_dir[nearest]
        cos = (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-9)
        wrong += int((cos < np.cos(np.pi / 4)).sum())
        total += len(a)
    return {"travel_share": float(np.mean(travel)), "push_median_steps": float(np.median(pushes)),
            "pushes_per_demo": len(pushes) / len(records), "nn_direction_error": wrong / total,
            "demos": len(records), "states": total}


def lengths(records: list[dict]) -> dict[str, float]:
    steps = np.array([r["steps"] for r in records if r["success"]], float)
    if not len(steps):
        return {}
    return {"mean": float(steps.mean()), "p50": float(np.percentile(steps, 50)),
            "p95": float(np.percentile(steps, 95)), "max": float(steps.max())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="pusht", help="pusht or pusht_full")
    parser.add_argument("--heldout", type=int, default=100)
    parser.add_argument("--takeovers", type=int, default=50)
    parser.add_argument("--demos", type=int, default=40)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    task = make_task(args.task)
    clock = time.perf_counter()
    _, held = episodes(task, task.reset(task.heldout_configs()[:args.heldout]))
    anchors = perturbed_anchors(task, task.heldout_configs()[:args.takeovers],
                                np.random.default_rng(0))
    _, takeover = episodes(task, task.restore(anchors))
    collect = task.sample_configs(np.random.default_rng(1), args.demos, exclude=task.reserved_layouts())
    _, demos = episodes(task, task.reset(collect))
    result = {
        "task": args.task, "horizon": task.horizon,
        "heldout": {"episodes": len(held), "successes": sum(r["success"] for r in held),
                    "steps": lengths(held)},
        "takeover": {"episodes": len(takeover), "successes": sum(r["success"] for r in takeover),
                     "steps": lengths(takeover)},
        "demos": {"successes": sum(r["success"] for r in demos), "steps": lengths(demos),
                  **imitability([r for r in demos if r["success"]])},
        "seconds": time.perf_counter() - clock,
    }
    print(json.dumps(result, indent=1))
    out = args.out or RESULTS / f"pusht_expert_{args.task}.json"
    out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
