"""Lift on robosuite: placement, anchors, the scripted expert, the store's checks."""
import numpy as np
import pytest

from diseil_ros.runner.expert_eval import evaluate_expert, perturbed_anchors
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import InvalidConfiguration


@pytest.fixture(scope="module")
def lift():
    return make_task("lift")


def test_reset_places_the_cube_where_the_configuration_says(lift):
    config = np.array([[0.02, -0.01, 0.3]])
    state = lift.reset(config)
    obs = lift.observe(state, "state")[0]
    assert obs.shape == lift.observation_shape("state") == (19,)
    np.testing.assert_allclose(obs[9:11], [0.02, -0.01], atol=1e-6)  # cube x, y
    assert np.array_equal(lift.configs_of(state), config)


def test_store_rejects_outside_the_workspace_and_out_of_reach(lift):
    assert lift.checker.check([0.0, 0.0, 1.0]) is None
    assert lift.checker.check([0.05, 0.0, 0.0])[0] == "workspace"
    with pytest.raises(InvalidConfiguration, match="outside"):
        lift.reset(np.array([[0.0, 0.2, 0.0]]))


def test_an_anchor_restores_the_episode_exactly(lift):
    rng = np.random.default_rng(1)
    state = lift.reset(lift.heldout_configs()[:2])
    for _ in range(8):
        state = lift.step(state, rng.uniform(-1, 1, (2, 7)))
    anchors = lift.anchor(state)
    actions = rng.uniform(-1, 1, (5, 2, 7))
    a = state
    for act in actions:
        a = lift.step(a, act)
    b = lift.restore(anchors)
    assert np.array_equal(b.t, state.t)
    for act in actions:
        b = lift.step(b, act)
    np.testing.assert_allclose(lift.observe(a, "state"), lift.observe(b, "state"), atol=1e-6)
    with pytest.raises(InvalidConfiguration, match="anchor"):
        lift.restore(anchors[:, :-1])


def test_the_expert_solves_fresh_starts_and_takes_over(lift):
    assert evaluate_expert(lift, 4).success_rate == 1.0
    assert evaluate_expert(lift, 4, takeover=True).success_rate == 1.0
    anchors = perturbed_anchors(lift, lift.heldout_configs()[:3], np.random.default_rng(0))
    assert len(anchors) == 3 and (anchors[:, 0] >= 5).all()


def test_descriptor_and_text(lift):
    state = lift.reset(lift.heldout_configs()[:1])
    anchor = lift.anchor(state)[0]
    phi = lift.descriptor(anchor, 10, 40)
    assert phi.shape == (6,) and phi[2] == 0.25 and phi[5] == 0.0
    assert "cube=(" in lift.describe_state(anchor) and "grasped=False" in lift.describe_state(anchor)


def test_camera_observation_and_frames():
    task = make_task("lift", cameras=True)
    state = task.reset(task.heldout_configs()[:2])
    images = task.observe(state, "image")
    assert images.shape == (2, 3, 84, 84) == (2, *task.observation_shape("image"))
    assert images.dtype == np.uint8 and images.std() > 5  # a scene, not a blank buffer
    frames = task.render_frames(task.anchor(state))
    assert frames.shape == (2, 256, 256, 3)
    with pytest.raises(RuntimeError, match="without cameras"):
        make_task("lift").observe(state, "image")


def test_sampled_starts_avoid_the_excluded_ones(lift):
    first = lift.sample_configs(np.random.default_rng(5), 4)
    again = lift.sample_configs(np.random.default_rng(5), 4, exclude={tuple(first[1])})
    assert tuple(first[1]) not in {tuple(c) for c in again}
    assert np.array_equal(again[[0, 2, 3]], first[[0, 2, 3]])
