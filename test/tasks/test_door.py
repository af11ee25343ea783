"""Door on robosuite: placement, scene state in anchors, descriptor, the tilted expert."""
import numpy as np
import pytest

from diseil_ros.runner.expert_eval import evaluate_expert
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import InvalidConfiguration


@pytest.fixture(scope="module")
def door():
    return make_task("door")


def test_reset_places_the_frame_where_the_configuration_says(door):
    configs = np.array([[-0.12, -0.35, -1.7], [-0.11, -0.36, -1.58]])
    state = door.reset(configs)
    obs = door.observe(state, "state")
    assert obs.shape == (2, *door.observation_shape("state")) == (2, 21)
    np.testing.assert_allclose(obs[:, 17:20], configs, atol=1e-6)  # frame x, y, yaw
    np.testing.assert_allclose(obs[:, 15:17], 0.0, atol=1e-9)  # hinge and latch closed
    # the handle moves with the frame: a different yaw puts it elsewhere
    assert np.linalg.norm(obs[0, 9:12] - obs[1, 9:12]) > 0.01


def test_store_rejects_poses_outside_the_padded_sampler_range(door):
    assert door.checker.check([-0.12, -0.35, -1.7]) is None
    assert door.checker.check([-0.10, -0.35, -1.7])[0] == "workspace"
    assert door.checker.check([-0.12, -0.35, -1.5])[0] == "workspace"
    with pytest.raises(InvalidConfiguration, match="outside"):
        door.reset(np.array([[-0.12, -0.30, -1.7]]))


def test_an_anchor_restores_the_door_pose_and_the_next_observation(door):
    rng = np.random.default_rng(2)
    configs = np.array([[-0.13, -0.34, -1.80], [-0.11, -0.36, -1.60]])
    state = door.reset(configs)
    for _ in range(6):
        state = door.step(state, rng.uniform(-1, 1, (2, 7)))
    anchors = door.anchor(state)
    action = rng.uniform(-1, 1, (2, 7))
    expected = door.observe(door.step(state, action), "state")
    door.reset(np.array([[-0.12, -0.35, -1.7]]))  # the simulator now holds another pose
    got = door.observe(door.step(door.restore(anchors), action), "state")
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_descriptor_on_a_constructed_half_open_door(door):
    state = door.reset(np.array([[-0.12, -0.35, -1.7]]))
    door._load(state.sim[0])
    door.env.sim.data.qpos[door.env.hinge_qpos_addr] = 0.2
    door.env.sim.forward()
    anchor = np.r_[state.t[0], state.config[0], door._save()]
    phi = door.descriptor(anchor, 30, 120)
    handle, _ = door._handle()
    eef, _ = door._eef()
    np.testing.assert_allclose(phi, [-0.12, -0.35, -1.7, 0.5, np.linalg.norm(handle - eef), 0.25],
                               atol=1e-6)
    assert "hinge=0.200" in door.describe_state(anchor)


def test_the_expert_opens_the_door_and_takes_over(door):
    assert evaluate_expert(door, 3).success_rate == 1.0
    assert evaluate_expert(door, 3, takeover=True, seed=1).success_rate == 1.0

