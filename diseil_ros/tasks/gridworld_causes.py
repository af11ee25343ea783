"""Ground-truth root causes of GridWorld failures, read off the privileged trajectory.

A failed GridWorld episode is one that ran out of moves. The policy sees only its
agent-centred view, which is a function of the agent's cell, so a deterministic policy
that misses the goal ends in a cycle of cells; how it ends, and where it first left a
shortest path, are the failure's ground truth. Labels use the store's vocabulary
(``config/constraints/gridworld.json``), so a language model's labels can be scored
against them.

Root cause, from the cycle the episode ends in (the last cell and its previous visit):

- ``wall_collision`` / ``obstacle_collision``: a cycle of one cell, the agent pushing
  into the grid's edge or into an obstacle (the move that leaves it in place);
- ``goal_overshoot``: a longer cycle through a cell next to the goal, which it passes by;
- ``oscillation``: a cycle of two cells, back and forth;
- ``wrong_turn``: a longer loop elsewhere;
- ``timeout``: the last cell was not visited before, the agent still wandering at the
  horizon (only a policy that acts stochastically gets here).

Phase, from the first step that does not shorten the BFS distance to the goal:
``departure`` (the first move), ``goal_approach`` (within 2 moves of the goal), or
``navigation``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from diseil_ros.constraints.checks import bfs_distances

MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))  # up, down, left, right (GridWorld's actions)
APPROACH_DISTANCE = 2


@dataclass(frozen=True)
class FailureCause:
    root_cause: str
    phase: str


def gridworld_cause(states: np.ndarray, actions: np.ndarray, final_state: np.ndarray,
                    rows: int, cols: int) -> FailureCause:
    """The cause of one failed episode from its privileged states (T, 13: agent row, col,
    t, then the configuration), its T actions and its final state."""
    states = np.asarray(states, float)
    acts = np.asarray(actions).reshape(-1).astype(int)
    if states.ndim != 2 or len(states) == 0 or len(acts) != len(states):
        raise ValueError(f"a trajectory needs T >= 1 states and T actions, got "
                         f"{states.shape} and {acts.shape}")
    config = states[0, 3:].astype(int)
    goal = (int(config[2]), int(config[3]))
    obstacles = {(int(r), int(c)) for r, c in config[4:].reshape(-1, 2)}
    cells = [(int(s[0]), int(s[1])) for s in states] + \
        [(int(final_state[0]), int(final_state[1]))]
    dist = bfs_distances(rows, cols, obstacles, goal)
    far = rows * cols
    first = next((t for t in range(len(acts))
                  if dist.get(cells[t + 1], far) >= dist.get(cells[t], far)), None)
    if first == 0:
        phase = "departure"
    elif first is not None and dist.get(cells[first], far) <= APPROACH_DISTANCE:
        phase = "goal_approach"
    else:
        phase = "navigation"
    return FailureCause(_terminal_cycle(cells, acts, dist, obstacles, rows, cols), phase)


def _terminal_cycle(cells: list[tuple[int, int]], acts: np.ndarray,
                    dist: dict[tuple[int, int], int], obstacles: set[tuple[int, int]],
                    rows: int, cols: int) -> str:
    last = cells[-1]
    before = [t for t in range(len(cells) - 1) if cells[t] == last]
    if not before:
        return "timeout"
    cycle = cells[before[-1]:-1]
    if len(cycle) == 1:
        dr, dc = MOVES[int(acts[-1])]
        target = (last[0] + dr, last[1] + dc)
        inside = 0 <= target[0] < rows and 0 <= target[1] < cols
        return "obstacle_collision" if inside and target in obstacles else "wall_collision"
    if any(dist.get(c) == 1 for c in cycle):
        return "goal_overshoot"
    return "oscillation" if len(set(cycle)) == 2 else "wrong_turn"
