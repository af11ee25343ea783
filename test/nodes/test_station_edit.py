"""The station's edit box starts from the proposed start: for an anchored start (a SELECT's
t* state), the configuration whose reset stands where the failure stood at t*."""
import numpy as np

from diseil_ros.msg import Start
from diseil_ros.nodes.station import editable_start
from diseil_ros.tasks import make_task


def test_an_anchored_start_is_edited_from_the_t_star_state():
    task = make_task("gridworld")
    config = task.heldout_configs()[0]
    state = task.reset(config[None, :])
    for _ in range(2):
        state = task.step(state, task.expert_actions(state))
    anchor = task.anchor(state)[0]
    shown = editable_start(task, Start(config=config.tolist(), from_anchor=True,
                                       anchor_state=anchor.tolist(), anchor_step=2))
    assert shown["start_is"] == "the t* state"
    assert shown["start"][:2] == anchor[:2].tolist() != config[:2].tolist()
    assert shown["start"][2:] == config[2:].tolist()


def test_a_configuration_start_is_edited_as_it_is():
    task = make_task("gridworld")
    config = task.heldout_configs()[1].tolist()
    shown = editable_start(task, Start(config=config))
    assert shown == {"start": config, "start_is": "the proposed start"}


class NoConfigurationAtAnchors:
    """A task whose anchored states are not configurations (as a robot arm's pose is not)."""

    def config_at(self, anchor):
        return None


def test_a_task_without_one_edits_the_episodes_start_and_says_so():
    shown = editable_start(NoConfigurationAtAnchors(), Start(
        config=[0.1, 0.2], from_anchor=True, anchor_state=[1.0, 2.0, 3.0]))
    assert shown["start"] == [0.1, 0.2] and "not a configuration" in shown["start_is"]
    assert np.isfinite(shown["start"]).all()
