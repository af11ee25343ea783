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


def test_store_keeps_the_block_off_the_walls_and_the_pusher_off_the_block(pusht):
    assert pusht.checker.check([256.0, 256.0, 0.0, 256.0, 100.0]) is None
    assert pusht.checker.check([110.0, 256.0, 0.0, 256.0, 450.0])[0] == "workspace"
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
