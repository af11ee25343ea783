import numpy as np
import pytest

from diseil_ros.tasks import InvalidConfiguration

LAYOUT = [0, 0, 4, 4, 1, 1, 2, 2, 3, 3]  # start (0,0), goal (4,4), obstacles on the diagonal
UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def test_reset_to_an_invalid_configuration_says_why(gridworld):
    with pytest.raises(InvalidConfiguration, match="no obstacle-free path"):
        gridworld.reset([0, 0, 4, 4, 0, 1, 1, 0, 3, 3])
    with pytest.raises(InvalidConfiguration, match="10 values"):
        gridworld.reset([0, 0, 4, 4])
    with pytest.raises(InvalidConfiguration, match="outside the 5x5 grid"):
        gridworld.reset([0, 0, 4, 7, 1, 1, 2, 2, 3, 3])


def test_walls_and_obstacles_block_moves(gridworld):
    state = gridworld.reset(LAYOUT)
    state = gridworld.step(state, [UP])  # wall
    assert state.agent.tolist() == [[0, 0]] and state.t.tolist() == [1]
    state = gridworld.step(state, [RIGHT])
    state = gridworld.step(state, [DOWN])  # (1,1) is an obstacle
    assert state.agent.tolist() == [[0, 1]]


def test_success_and_horizon(gridworld):
    state = gridworld.reset([0, 0, 0, 3, 1, 1, 2, 2, 3, 3])
    for _ in range(3):
        state = gridworld.step(state, [RIGHT])
    assert state.success[0] and state.done[0]
    state = gridworld.reset(LAYOUT)
    for _ in range(gridworld.horizon):
        state = gridworld.step(state, [UP])
    assert state.done[0] and not state.success[0] and state.t[0] == gridworld.horizon


def test_descriptor_on_a_constructed_state(gridworld):
    anchor = np.array([1, 3, 4, *LAYOUT], float)  # agent (1,3) at t=4, goal (4,4)
    phi = gridworld.descriptor(anchor, t_star=4, episode_length=16)
    # agent cell, signed offset to goal, progress t*/T, Manhattan distance
    assert phi.tolist() == [1.0, 3.0, 3.0, 1.0, 0.25, 4.0]


def test_anchor_restore_reproduces_the_next_observation(gridworld):
    state = gridworld.reset(gridworld.heldout_configs()[:5])
    for action in [RIGHT, DOWN, DOWN]:
        state = gridworld.step(state, np.full(5, action))
    restored = gridworld.restore(gridworld.anchor(state))
    for kind in ("state", "image"):
        assert np.array_equal(gridworld.observe(restored, kind), gridworld.observe(state, kind))
    a = gridworld.step(state, np.full(5, LEFT))
    b = gridworld.step(restored, np.full(5, LEFT))
    assert np.array_equal(gridworld.observe(a, "state"), gridworld.observe(b, "state"))
    assert np.array_equal(a.t, b.t)


def test_restore_rejects_bad_anchors(gridworld):
    with pytest.raises(InvalidConfiguration, match="free in-grid cell"):
        gridworld.restore([1, 1, 0, *LAYOUT])  # standing on an obstacle
    with pytest.raises(InvalidConfiguration, match="13 values"):
        gridworld.restore([1, 1, 0])
    for t in (10**6, gridworld.horizon, -1):  # an anchor past the horizon is no episode
        with pytest.raises(InvalidConfiguration, match="step must be in"):
            gridworld.restore([0, 0, t, *LAYOUT])


def test_expert_solves_every_heldout_start_on_a_shortest_path(gridworld):
    from diseil_ros.constraints.checks import bfs_path

    for config in gridworld.heldout_configs()[:50]:
        demo = gridworld.expert_demonstration(gridworld.reset(config), "state")
        cells = [tuple(int(v) for v in config[i:i + 2]) for i in range(0, 10, 2)]
        shortest = bfs_path(5, 5, set(cells[2:]), cells[0], cells[1])
        assert demo.success and demo.expert_steps == len(shortest) - 1


def test_heldout_set_is_fixed_and_disjoint_from_collection(gridworld):
    heldout = gridworld.heldout_configs()
    assert len(heldout) == 200 and len({tuple(c) for c in heldout}) == 200
    excluded = {tuple(c) for c in heldout}
    drawn = gridworld.sample_configs(np.random.default_rng(1), 500, exclude=excluded)
    assert not excluded & {tuple(c) for c in drawn}
    assert all(gridworld.checker.check(c) is None for c in drawn)


def test_observations(gridworld):
    state = gridworld.reset(LAYOUT)
    obs = gridworld.observe(state, "state")
    assert obs.shape == (1, 162) and obs.dtype == np.float32
    planes = obs.reshape(2, 9, 9)
    # agent at (0,0) is the view centre (4,4): the goal (4,4) is at view (8,8)
    assert planes[1, 8, 8] == 1 and planes[1].sum() == 1
    assert planes[0, 5, 5] == 1 and planes[0, 3, 4] == 1  # obstacle (1,1); the wall above
    image = gridworld.observe(state, "image")
    assert image.shape == (1, 3, 27, 27) and image.dtype == np.uint8
    assert image[0, :, 13, 13].tolist() == [255, 0, 0]  # the agent, red, in the centre
    assert image[0, :, 25, 25].tolist() == [0, 255, 0]  # the goal
    with pytest.raises(ValueError, match="observation kind"):
        gridworld.observe(state, "lidar")
