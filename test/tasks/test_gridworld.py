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
    excluded = {gridworld.layout_key(c) for c in heldout}  # exclusion compares layouts
    drawn = gridworld.sample_configs(np.random.default_rng(1), 500, exclude=excluded)
    assert not excluded & {gridworld.layout_key(c) for c in drawn}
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


def test_a_layout_is_the_same_whatever_order_its_obstacles_are_listed_in(gridworld):
    shuffled = [0, 0, 4, 4, 3, 3, 1, 1, 2, 2]
    assert gridworld.layout_key(np.array(LAYOUT, float)) == gridworld.layout_key(np.array(shuffled, float))
    assert gridworld.layout_key(np.array(LAYOUT, float)) != gridworld.layout_key(
        np.array([0, 0, 4, 4, 1, 1, 2, 2, 3, 2], float))
    # a draw excluded by its key is excluded in any obstacle order
    excluded = {gridworld.layout_key(np.array(shuffled, float))}
    drawn = gridworld.sample_configs(np.random.default_rng(3), 300, exclude=excluded)
    assert not excluded & {gridworld.layout_key(c) for c in drawn}


def test_validation_is_fixed_and_disjoint_from_heldout_and_collection(gridworld):
    validation, heldout = gridworld.validation_configs(), gridworld.heldout_configs()
    assert len(validation) == len(heldout) == 200
    keys = {gridworld.layout_key(c) for c in validation}
    assert len(keys) == 200 and not keys & {gridworld.layout_key(c) for c in heldout}
    reserved = gridworld.reserved_layouts()
    assert len(reserved) == 400
    drawn = gridworld.sample_configs(np.random.default_rng(1), 500, exclude=reserved)
    assert not reserved & {gridworld.layout_key(c) for c in drawn}
    assert np.array_equal(validation, gridworld.validation_configs())


@pytest.mark.parametrize("kind", ["state", "image"])
def test_symmetric_copies_are_the_views_of_the_turned_and_mirrored_layouts(gridworld, kind):
    """Turn or mirror the whole layout, observe it, and compare with the turned or mirrored
    view of the original; the expert's move in the turned layout is the relabelled move
    (on a layout with one shortest path, so the BFS tie-break cannot differ)."""
    layout = np.array([[2, 0, 2, 4, 1, 2, 3, 2, 0, 0]], float)  # start (2,0), goal (2,4)
    state = gridworld.reset(layout)
    state = gridworld.step(state, np.array([RIGHT]))  # agent at (2,1): the path is (2,2)...
    obs = gridworld.observe(state, kind)
    copies, labels = gridworld.symmetric_copies(obs, np.array([RIGHT]), kind)
    assert copies.shape == (8, *obs.shape[1:]) and np.array_equal(copies[0], obs[0])
    n = gridworld.rows - 1

    def turned(cell, k, flip):  # the same symmetry on absolute cells of the 5x5 grid
        r, c = cell
        if flip:
            c = n - c
        for _ in range(k):
            r, c = n - c, r
        return [r, c]

    index = 0
    for flip in (False, True):
        for k in range(4):
            cells = [turned(layout[0, 2 * i:2 * i + 2].astype(int), k, flip) for i in range(5)]
            moved = gridworld.reset(np.array([sum(cells, [])], float))
            moved.agent = np.array([turned(state.agent[0], k, flip)])
            assert np.array_equal(gridworld.observe(moved, kind)[0], copies[index]), (k, flip)
            assert gridworld.expert_actions(moved)[0] == labels[index], (k, flip)
            index += 1


def test_bridge_starts_fill_the_rectangle_between_two_failures(gridworld):
    # failure A: agent at (0, 2) in the layout goal (4, 4), obstacles on the diagonal;
    # failure B: agent at (1, 0) in the layout goal (0, 4), obstacles (2,1), (2,3), (3,2).
    layout_a = [0, 0, 4, 4, 1, 1, 2, 2, 3, 3]
    layout_b = [4, 0, 0, 4, 2, 1, 2, 3, 3, 2]
    a = np.array([0, 2, 3, *layout_a], float)
    b = np.array([1, 0, 5, *layout_b], float)
    starts = gridworld.bridge_starts(a, b)
    # the rectangle rows 0-1 x cols 0-2, in A's layout then B's; refused: (1, 1), an
    # obstacle of A, and (0, 2), 2 moves from B's goal (the store asks for 3)
    cells_a = [(0, 0), (0, 1), (0, 2), (1, 0), (1, 2)]
    cells_b = [(0, 0), (0, 1), (1, 0), (1, 1), (1, 2)]
    expected = [[*c, *layout_a[2:]] for c in cells_a] + [[*c, *layout_b[2:]] for c in cells_b]
    assert starts.tolist() == expected
    assert all(gridworld.checker.check(s) is None for s in starts)
    # the start descriptor: cell, offset to the goal, progress 0, Manhattan distance
    assert gridworld.start_descriptor(starts[1]).tolist() == [0, 1, 4, 3, 0, 7]


def test_optimal_actions_are_every_move_onto_a_shortest_path(gridworld):
    # agent (0, 0), goal (2, 2), obstacles (1, 1), (0, 4), (4, 4): down and right tie at 4
    # steps; agent (2, 1): only right (up is blocked, left and down lengthen the path)
    layout = [0, 0, 2, 2, 1, 1, 0, 4, 4, 4]
    anchors = np.array([[0, 0, 0, *layout], [2, 1, 3, *layout], [2, 2, 4, *layout]], float)
    up, down, left, right = range(4)
    optimal = gridworld.optimal_actions(anchors)
    assert np.flatnonzero(optimal[0]).tolist() == [down, right]
    assert np.flatnonzero(optimal[1]).tolist() == [right]
    assert not optimal[2].any()  # on the goal nothing is left to do
    expert = gridworld.expert_actions_at(anchors[:2])
    assert optimal[np.arange(2), expert].all()  # the expert's tie-break is one of them


def test_an_anchored_state_as_a_configuration_starts_the_agent_where_it_stood(gridworld):
    anchor = np.array([1, 3, 4, *LAYOUT], float)  # agent (1,3) at t=4
    config = gridworld.config_at(anchor)
    assert config.tolist() == [1.0, 3.0, *LAYOUT[2:]]  # the layout, started on (1,3)
    state = gridworld.reset(config[None, :])
    assert state.agent[0].tolist() == [1, 3] and state.t[0] == 0
    assert np.array_equal(gridworld.observe(state, "image"),
                          gridworld.observe(gridworld.restore(anchor[None, :]), "image"))
    with pytest.raises(InvalidConfiguration):
        gridworld.config_at(np.array([9, 9, 0, *LAYOUT], float))
