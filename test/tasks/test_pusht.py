"""Push-T on gym-pusht: placement, anchors, observations, the store's checks, the push
planner, the descriptor."""
import numpy as np
import pytest

from diseil_ros.runner.expert_eval import evaluate_expert
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import InvalidConfiguration
from diseil_ros.tasks.pusht_expert import OUTLINE, to_world


@pytest.fixture(scope="module")
def pusht():
    return make_task("pusht")


@pytest.fixture(scope="module")
def pusht_full():
    return make_task("pusht_full")


# ManiSkill3 PushT-v1's starts by hand, in px: through the goal's frame (goal (-0.156, -0.1) m
# at 5 pi / 3 there; (256, 256) at pi / 4 here, its centre of mass 37.5 px down the stem),
# at 600 px/m. The corner goal + (-0.1, -0.1) m is (-0.1, -0.1) rotated by -5 pi / 3 =
# (-0.1366, 0.0366) m in the goal's frame -> (-81.96, 21.96 + 37.5) px in the block's frame
# -> rotated by pi / 4 onto (256, 256): (302.97, 240.09). Likewise the other three.
PAPER_BOX = np.array([[302.97, 240.09], [271.91, 356.00], [98.04, 309.41], [129.10, 193.50]])
PAPER_PUSHER = np.array([32.56, 127.26])  # (-0.321, 0.284) m the same way


def _box_coordinates(centres: np.ndarray) -> np.ndarray:
    """(u, v) of points in the box corner + u (B - A) + v (D - A)."""
    a = PAPER_BOX[0]
    edges = np.stack([PAPER_BOX[1] - a, PAPER_BOX[3] - a])
    return (centres - a) @ np.linalg.inv(edges)


def test_the_paper_variant_starts_as_maniskill_pusht_v1(pusht):
    starts = np.concatenate([pusht.heldout_configs(), pusht.validation_configs()])
    np.testing.assert_allclose(starts[:, 3:], np.broadcast_to(PAPER_PUSHER, (len(starts), 2)))
    # the T's centre of mass (0, 37.5) in its frame lies in the box, which it fills
    centres = np.stack([to_world(c[:3], np.array([[0.0, 37.5]]))[0] for c in starts])
    uv = _box_coordinates(centres)
    assert (uv >= -1e-3).all() and (uv <= 1 + 1e-3).all()
    assert (uv.min(0) < 0.05).all() and (uv.max(0) > 0.95).all()
    # any angle: every quarter turn holds a fair share of the 200 starts
    quarters = np.histogram(starts[:, 2], bins=4, range=(-np.pi, np.pi))[0]
    assert (quarters > 30).all(), quarters
    box = np.linalg.norm(PAPER_BOX[1] - PAPER_BOX[0]), np.linalg.norm(PAPER_BOX[3] - PAPER_BOX[0])
    np.testing.assert_allclose(box, (120.0, 180.0), atol=0.02)  # 0.2 x 0.3 m at 600 px/m


def test_the_store_holds_the_hand_computed_box(pusht):
    spawn = pusht.store.node("spawn").properties
    corner, edges = np.asarray(spawn["centre_corner"]), np.asarray(spawn["centre_edges"])
    np.testing.assert_allclose([corner, corner + edges[0], corner + edges[0] + edges[1],
                                corner + edges[1]], PAPER_BOX, atol=0.02)
    np.testing.assert_allclose(spawn["agent_start"], PAPER_PUSHER)


def test_the_paper_store_keeps_the_tee_inside_the_walls(pusht):
    assert pusht.checker.check([200.0, 250.0, 0.3, *PAPER_PUSHER]) is None
    # origin inside the workspace, but the stem turned to -x reaches past the left wall
    verdict = pusht.checker.check([60.0, 250.0, np.pi / 2, 300.0, 100.0])
    assert verdict[0] == "workspace" and "walls" in verdict[1]


def test_the_full_variant_draws_from_the_whole_workspace(pusht_full):
    starts = pusht_full.heldout_configs()
    assert starts[:, 3].std() > 50 and starts[:, 0].min() >= 130 and starts[:, 0].max() <= 382
    assert pusht_full.name == "pusht_full" and pusht_full.horizon == 300


def test_reset_places_block_and_pusher_where_the_configuration_says(pusht):
    config = np.array([[200.0, 300.0, 0.5, 400.0, 100.0]])
    state = pusht.reset(config)
    obs = pusht.observe(state, "state")[0]
    assert obs.shape == pusht.observation_shape("state") == (6,)
    # (p - 256) / 256 for the pusher and the block; the angle as sin, cos
    np.testing.assert_allclose(obs, [144 / 256, -156 / 256, -56 / 256, 44 / 256,
                                     np.sin(0.5), np.cos(0.5)], atol=1e-6)
    np.testing.assert_allclose(state.sim[0, [4, 5, 6]], [200.0, 300.0, 0.5])  # angle set first
    assert np.array_equal(pusht.configs_of(state), config) and not state.success[0]
    image = pusht.observe(state, "image")
    assert image.shape == (1, 3, 96, 96) and image.dtype == np.uint8


def test_the_goal_pose_is_a_success_and_the_action_is_a_normalised_target(pusht):
    goal = np.asarray(pusht.store.node("succ").properties["goal_pose"])
    state = pusht.reset(np.array([[goal[0], goal[1], goal[2], 60.0, 60.0]]))
    assert state.coverage[0] == pytest.approx(1.0) and state.success[0]
    state = pusht.reset(np.array([[200.0, 300.0, 0.0, 60.0, 60.0]]))
    for _ in range(30):  # the PD loop brings the pusher to the commanded target
        state = pusht.step(state, np.array([[-0.5, -0.5]]))
    np.testing.assert_allclose(state.sim[0, :2], [128.0, 128.0], atol=1.0)


def test_store_keeps_the_block_off_the_walls_and_the_pusher_off_the_block(pusht, pusht_full):
    assert pusht_full.checker.check([256.0, 256.0, 0.0, 256.0, 100.0]) is None
    assert pusht_full.checker.check([110.0, 256.0, 0.0, 256.0, 450.0])[0] == "workspace"
    # the stem hangs 120 px below the bar's top edge: a pusher at +60 px is inside it
    verdict = pusht.checker.check([256.0, 256.0, 0.0, 256.0, 316.0])
    assert verdict[0] == "clearance"
    with pytest.raises(InvalidConfiguration, match="clearance"):
        pusht.reset(np.array([[256.0, 256.0, 0.0, 256.0, 316.0]]))
    for config in pusht.heldout_configs():  # every held-out start passes, none touches the T
        assert pusht.checker.check(config) is None


def test_heldout_and_validation_starts_are_disjoint_and_fixed(pusht):
    heldout, validation = pusht.heldout_configs(), pusht.validation_configs()
    assert len(heldout) == 100 and len(validation) == 100
    assert not {tuple(c) for c in heldout} & {tuple(c) for c in validation}
    assert np.array_equal(heldout, make_task("pusht").heldout_configs())


def test_an_anchor_restores_the_episode_exactly(pusht):
    rng = np.random.default_rng(1)
    state = pusht.reset(pusht.heldout_configs()[:2])
    for _ in range(6):
        state = pusht.step(state, rng.uniform(-0.6, 0.6, (2, 2)))
    anchors = pusht.anchor(state)
    actions = rng.uniform(-0.6, 0.6, (8, 2, 2))
    a = state
    for act in actions:
        a = pusht.step(a, act)
    b = pusht.restore(anchors)
    for act in actions:
        b = pusht.step(b, act)
    assert np.array_equal(a.sim, b.sim) and np.array_equal(a.t, b.t)
    with pytest.raises(InvalidConfiguration, match="anchor"):
        pusht.restore(anchors[:, :-1])
    bad = anchors.copy()
    bad[0, 0] = pusht.horizon
    with pytest.raises(InvalidConfiguration, match="step"):
        pusht.restore(bad)


def test_the_expert_pushes_to_the_goal_from_a_start_and_a_takeover(pusht):
    assert evaluate_expert(pusht, 1).success_rate == 1.0
    assert evaluate_expert(pusht, 1, takeover=True).success_rate == 1.0


def test_descriptor_and_text(pusht):
    state = pusht.reset(np.array([[200.0, 300.0, np.pi / 2, 400.0, 100.0]]))
    anchor = pusht.anchor(state)[0]
    phi = pusht.descriptor(anchor, 10, 40)
    centre = to_world(np.array([200.0, 300.0, np.pi / 2]), np.array([[0.0, 45.0]]))[0]
    np.testing.assert_allclose(centre, [155.0, 300.0])  # the stem hangs to -x at +90 degrees
    distance = np.hypot(400 - 155, 100 - 300) / 512
    np.testing.assert_allclose(phi, [200 / 512, 300 / 512, 1.0, 0.0, 0.25, distance], atol=1e-9)
    assert "block=(200.0,300.0)" in pusht.describe_state(anchor)
    frames = pusht.render_frames(anchor[None])
    assert frames.shape == (1, 256, 256, 3) and frames.std() > 0


def test_outline_is_the_simulators_tee(pusht):
    state = pusht.reset(np.array([[200.0, 300.0, 0.3, 400.0, 100.0]]))
    pusht._load(state.sim[0])
    keypoints = pusht.env.get_keypoints(pusht.env._block_shapes)  # gym-pusht's own vertices
    outline = to_world(np.array([200.0, 300.0, 0.3]), OUTLINE)
    # the bar's four corners and the stem's four are the outline's eight vertices
    gaps = np.linalg.norm(keypoints[:, None, :] - outline[None, :, :], axis=2)
    assert (gaps.min(axis=1) < 1e-6).all() and (gaps.min(axis=0) < 1e-6).all()
