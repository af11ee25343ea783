"""Wipe on robosuite: the layout a configuration makes, the wiped set in anchors, the
descriptor, the wiping expert."""
import numpy as np
import pytest

from diseil_ros.runner.expert_eval import evaluate_expert
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import InvalidConfiguration
from diseil_ros.tasks.wipe import COVERAGE, N_MARKERS, TABLE_XY, marker_layout


@pytest.fixture(scope="module")
def wipe():
    return make_task("wipe")


def test_a_layout_is_a_path_on_the_table():
    xy = marker_layout(0.25, 0.2, 0.5, 0.02)
    assert xy.shape == (N_MARKERS, 2)
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    assert steps.max() <= 0.005 + 1e-9 and np.median(steps) == pytest.approx(0.005)
    assert (np.abs(xy - TABLE_XY) <= np.array(COVERAGE) + 1e-9).all()
    straight = marker_layout(0.1, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(straight[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(straight[10], [0.15, 0.0])


def test_reset_puts_the_markers_of_the_configuration_on_the_table(wipe):
    config = np.array([0.1, -0.1, 1.0, -0.01])
    state = wipe.reset(config[None])
    wipe._load(state.sim[0])
    sim = wipe.env.sim
    world = np.stack([sim.data.body_xpos[b][:2] for b in wipe._marker_bodies])
    np.testing.assert_allclose(world, marker_layout(*config), atol=1e-9)
    assert wipe.env.wiped_markers == []
    assert wipe.observe(state, "state").shape == (1, 20)


def test_store_rejects_layouts_off_the_coverage_area(wipe):
    assert wipe.checker.check([0.1, 0.0, 0.0, 0.0]) is None
    assert wipe.checker.check([0.3, 0.0, 0.0, 0.0])[0] == "workspace"
    assert wipe.checker.check([0.1, 0.0, 0.0, 0.05])[0] == "workspace"
    with pytest.raises(InvalidConfiguration, match="outside"):
        wipe.reset(np.array([[0.1, 0.3, 0.0, 0.0]]))


def test_an_anchor_carries_the_wiped_markers(wipe):
    configs = wipe.heldout_configs()[:2]
    state = wipe.reset(configs)
    for _ in range(40):
        state = wipe.step(state, wipe.expert_actions(state))
    anchors = wipe.anchor(state)
    wiped = [int(wipe.descriptor(a, 0, 1)[4]) for a in anchors]
    assert all(w < N_MARKERS for w in wiped) and min(wiped) < N_MARKERS - 5  # some wiped
    action = wipe.expert_actions(state)
    expected = wipe.observe(wipe.step(state, action), "state")
    wipe.reset(wipe.heldout_configs()[5:6])  # another layout, nothing wiped
    restored = wipe.restore(anchors)
    got = wipe.observe(wipe.step(restored, action), "state")
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_descriptor_on_a_constructed_partly_wiped_layout(wipe):
    config = np.array([0.1, -0.1, 0.3, 0.0])
    state = wipe.reset(config[None])
    wipe._load(state.sim[0])
    wipe._set_scene_state(np.r_[config, np.r_[np.ones(30), np.zeros(70)]])
    anchor = np.r_[0, config, wipe._save()]
    phi = wipe.descriptor(anchor, 50, 200)
    centroid = marker_layout(*config)[30:].mean(axis=0)
    eef, _ = wipe._eef()
    np.testing.assert_allclose(phi, [*centroid, 0.3, np.linalg.norm(centroid - eef[:2]), 70, 0.25],
                               atol=1e-9)
    assert "remaining=70/100" in wipe.describe_state(anchor)


def test_the_expert_wipes_everything_and_takes_over(wipe):
    assert evaluate_expert(wipe, 3).success_rate == 1.0
    assert evaluate_expert(wipe, 3, takeover=True).success_rate == 1.0

