"""How good the scripted expert is: from held-out starts, and from anchored mid-episode
states (the takeover a SELECT prescription asks of it)."""
from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from diseil_ros.tasks.base import Task, drive


@dataclass
class ExpertEvaluation:
    episodes: int
    successes: int
    mean_steps: float
    takeover: bool

    @property
    def success_rate(self) -> float:
        return self.successes / max(1, self.episodes)


def perturbed_anchors(task: Task[Any], configs: np.ndarray, rng: np.random.Generator,
                      steps: tuple[int, int] | None = None, expert_share: float = 0.5) -> np.ndarray:
    """Anchors reached by a weak controller: at each step the expert's action with
    probability ``expert_share``, else a uniform random action, for a number of steps drawn
    per episode from ``steps`` (default 5 to half the horizon). The states so reached lie
    along the task (a grasp half made, a door half open) and off it; episodes that finished
    before their stop are dropped."""
    low, high = steps or (5, task.horizon // 2)
    stop = rng.integers(low, high + 1, len(configs))
    anchors: list[np.ndarray | None] = [None] * len(configs)
    taken = 0  # steps so far

    def keep_anchors(state: Any) -> None:
        for i in np.flatnonzero((stop == taken) & ~state.done):
            anchors[i] = task.anchor(state)[i]

    def weak(state: Any, live: np.ndarray) -> np.ndarray:
        nonlocal taken
        keep_anchors(state)
        taken += 1
        noise: np.ndarray
        if task.action_kind == "discrete":
            noise = rng.integers(0, task.n_actions, len(configs))
        else:
            noise = rng.uniform(-1.0, 1.0, (len(configs), task.action_dim))
        use_expert = rng.random(len(configs)) < expert_share
        actions = np.where(use_expert.reshape(-1, *[1] * (noise.ndim - 1)),
                           task.expert_actions(state), noise)
        chosen: np.ndarray = actions[live]
        return chosen

    keep_anchors(drive(task, task.reset(configs), weak, max_steps=int(stop.max())))
    return np.stack([a for a in anchors if a is not None])


def evaluate_expert(task: Task[Any], episodes: int, takeover: bool = False,
                    seed: int = 0, progress: bool = False) -> ExpertEvaluation:
    """The expert from the first ``episodes`` held-out starts, or (``takeover``) from
    anchored states reached from them by the weak controller of ``perturbed_anchors``
    (drawing more starts until ``episodes`` anchors exist); success within one horizon of
    expert steps from wherever the expert starts."""
    configs = task.heldout_configs()
    if takeover:
        rng = np.random.default_rng(seed)
        anchors = perturbed_anchors(task, configs[:episodes], rng)
        extra = episodes
        while len(anchors) < episodes and extra < len(configs):
            more = perturbed_anchors(task, configs[extra:extra + episodes - len(anchors)], rng)
            anchors, extra = np.concatenate([anchors, more]), extra + episodes
        state = task.restore(anchors[:episodes])
    else:
        state = task.reset(configs[:episodes])
    start_t = state.t.copy()
    # the episodes run as one batch: the bar counts its steps, and the episodes still going
    bar = tqdm(total=task.horizon, desc=f"{task.name} expert", unit="step", disable=not progress,
               mininterval=1.0, file=sys.stderr)

    def expert(s: Any, live: np.ndarray) -> np.ndarray:
        bar.update(1)
        bar.set_postfix_str(f"{len(live)} of {s.batch} episodes going", refresh=False)
        chosen: np.ndarray = np.asarray(task.expert_actions(s))[live]
        return chosen

    # a takeover gets a full horizon from its anchor, as a SELECT demonstration does
    try:
        state = drive(task, state, expert, expert=True, max_steps=task.horizon)
    finally:
        bar.close()
    return ExpertEvaluation(state.batch, int(state.success.sum()),
                            float(np.mean(state.t - start_t)), takeover)
