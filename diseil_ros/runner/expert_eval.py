"""How good the scripted expert is: from held-out starts, and from anchored mid-episode
states (the takeover a SELECT prescription asks of it)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from diseil_ros.tasks.base import Task


@dataclass
class ExpertEvaluation:
    episodes: int
    successes: int
    mean_steps: float
    takeover: bool

    @property
    def success_rate(self) -> float:
        return self.successes / max(1, self.episodes)


def perturbed_anchors(task: Task, configs: np.ndarray, rng: np.random.Generator,
                      steps: tuple[int, int] = (5, 30)) -> np.ndarray:
    """Anchors reached by a weak controller: uniform random actions for a random number of
    steps (drawn per episode from ``steps``), keeping the episodes that are still running."""
    state = task.reset(configs)
    stop = rng.integers(steps[0], steps[1] + 1, len(configs))
    anchors: list[np.ndarray | None] = [None] * len(configs)
    for step in range(int(stop.max()) + 1):
        for i in np.flatnonzero((stop == step) & ~state.done):
            anchors[i] = task.anchor(state)[i]
        if step == stop.max():
            break
        if task.action_kind == "discrete":
            actions = rng.integers(0, task.n_actions, len(configs))
        else:
            actions = rng.uniform(-1.0, 1.0, (len(configs), task.action_dim))
        state = task.step(state, actions)
    return np.stack([a for a in anchors if a is not None])


def evaluate_expert(task: Task, episodes: int, takeover: bool = False,
                    seed: int = 0) -> ExpertEvaluation:
    """The expert from the first ``episodes`` held-out starts, or (``takeover``) from
    anchored states perturbed away from them; success within the task's horizon."""
    configs = task.heldout_configs()[:episodes]
    if takeover:
        state = task.restore(perturbed_anchors(task, configs, np.random.default_rng(seed)))
    else:
        state = task.reset(configs)
    start_t = state.t.copy()
    while not state.done.all():
        state = task.step(state, task.expert_actions(state))
    return ExpertEvaluation(state.batch, int(state.success.sum()),
                            float(np.mean(state.t - start_t)), takeover)
