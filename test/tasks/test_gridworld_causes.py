"""Ground-truth GridWorld failure causes, on hand-built trajectories.

Layout (5 x 5): start (0, 0), goal (0, 4), obstacles (0, 2), (3, 3), (4, 4). BFS moves to
the goal: (0, 0) 6, (1, 0) 5, (0, 1) 5, (1, 3) 2, (1, 4) 1, (2, 4) 2.
"""
import numpy as np
import pytest

from diseil_ros.tasks.gridworld_causes import gridworld_cause

UP, DOWN, LEFT, RIGHT = range(4)
CONFIG = [0, 0, 0, 4, 0, 2, 3, 3, 4, 4]


def trajectory(cells, actions):
    """Privileged states (agent row, col, t, *config) before each step, and the final one."""
    rows = [[r, c, t, *CONFIG] for t, (r, c) in enumerate(cells)]
    return np.array(rows[:-1], float), np.array(actions), np.array(rows[-1], float)


def cause(cells, actions):
    found = gridworld_cause(*trajectory(cells, actions), rows=5, cols=5)
    return found.root_cause, found.phase


def test_pushing_into_an_obstacle_is_an_obstacle_collision():
    cells = [(0, 0), (0, 1), (0, 1), (0, 1), (0, 1)]
    assert cause(cells, [RIGHT, RIGHT, RIGHT, RIGHT]) == ("obstacle_collision", "navigation")


def test_pushing_into_the_edge_from_the_start_is_a_wall_collision_at_departure():
    assert cause([(0, 0)] * 4, [UP, UP, UP]) == ("wall_collision", "departure")


def test_back_and_forth_is_an_oscillation():
    cells = [(0, 0), (1, 0), (0, 0), (1, 0), (0, 0), (1, 0)]
    assert cause(cells, [DOWN, UP, DOWN, UP, DOWN]) == ("oscillation", "navigation")


def test_passing_next_to_the_goal_is_an_overshoot_in_the_approach():
    cells = [(1, 3), (1, 4), (2, 4), (1, 4), (2, 4)]
    assert cause(cells, [RIGHT, DOWN, UP, DOWN]) == ("goal_overshoot", "goal_approach")


def test_a_loop_of_four_cells_away_from_the_goal_is_a_wrong_turn():
    """(1, 0) -> (2, 0) already leaves the shortest path: the first move."""
    cells = [(1, 0), (2, 0), (2, 1), (3, 1), (3, 0), (2, 0), (2, 1)]
    assert cause(cells, [DOWN, RIGHT, DOWN, LEFT, UP, RIGHT]) == ("wrong_turn", "departure")


def test_a_last_cell_never_visited_before_is_a_timeout():
    cells = [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert cause(cells, [DOWN, DOWN, DOWN]) == ("timeout", "navigation")


def test_a_malformed_trajectory_is_refused():
    states, actions, final = trajectory([(0, 0), (1, 0)], [DOWN])
    with pytest.raises(ValueError, match="T actions"):
        gridworld_cause(states, np.array([DOWN, DOWN]), final, rows=5, cols=5)


def test_every_label_is_in_the_store_vocabulary(gridworld):
    md = gridworld.store.metadata
    rng = np.random.default_rng(3)
    for config in gridworld.sample_configs(rng, 20):
        state = gridworld.reset(config[None])
        states, actions = [], []
        for _ in range(gridworld.horizon):
            if state.done[0]:
                break
            states.append(gridworld.anchor(state)[0])
            actions.append(int(rng.integers(4)))
            state = gridworld.step(state, np.array(actions[-1:]))
        root, phase = gridworld.failure_cause(np.array(states), np.array(actions),
                                              gridworld.anchor(state)[0])
        assert root in md.root_causes and phase in md.phases
