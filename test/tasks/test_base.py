"""What every task shares: validate() checks each distinct configuration once; a simulated
task's anchors."""
import re

import numpy as np
import pytest

from diseil_ros.tasks import InvalidConfiguration, make_task
from diseil_ros.tasks.base import SimulatedState, SimulatorAnchors

VALID = [[0, 0, 4, 4, 1, 1, 2, 2, 3, 3], [0, 0, 0, 3, 1, 1, 2, 2, 3, 3]]
BLOCKED = [0, 0, 4, 4, 0, 1, 1, 0, 3, 3]  # the start is walled in


def test_a_configuration_already_accepted_is_not_checked_again():
    task = make_task("gridworld")
    checked = []
    check = task.checker.check
    task.checker.check = lambda config: checked.append(tuple(config)) or check(config)
    task.validate(np.array(VALID))
    task.validate(np.array(VALID))
    task.validate(np.array(VALID[1]))
    assert checked == [tuple(map(float, c)) for c in VALID]


def test_a_rejected_configuration_is_rejected_every_time_beside_accepted_ones():
    task = make_task("gridworld")
    task.validate(np.array(VALID))
    for _ in range(2):
        with pytest.raises(InvalidConfiguration, match="configuration 2 rejected"):
            task.validate(np.array([*VALID, BLOCKED]))


def test_the_memo_starts_over_when_full():
    task = make_task("gridworld")
    task.ACCEPTED_MEMO_SIZE = 1
    task.validate(np.array(VALID))
    assert len(task._accepted) == 1


class _TwoFieldSim(SimulatorAnchors):
    """A simulated task of 2 configuration values and 3 simulator values, horizon 10."""

    name, config_length, horizon, sim_width = "toy", 2, 10, 3

    def validate(self, configs):
        return np.asarray(configs, float)


def test_simulator_anchors_split_and_refuse_as_a_restore_needs():
    task = _TwoFieldSim()
    state = SimulatedState(t=np.array([4]), done=np.zeros(1, bool), success=np.zeros(1, bool),
                           config=np.array([[1.0, 2.0]]), sim=np.array([[3.0, 4.0, 5.0]]))
    anchor = task.anchor(state)
    assert anchor.tolist() == [[4.0, 1.0, 2.0, 3.0, 4.0, 5.0]]
    t, config, sim = task._anchor_parts(anchor)
    assert t.tolist() == [4] and config.tolist() == [[1.0, 2.0]] and sim.tolist() == [[3.0, 4.0, 5.0]]
    for bad, words in (([4.0, 1.0, 2.0, 3.0, 4.0], "a toy anchor has 6 values"),
                       ([4.0, 1.0, np.nan, 3.0, 4.0, 5.0], "must be finite"),
                       ([4.5, 1.0, 2.0, 3.0, 4.0, 5.0], "a whole number"),
                       ([10.0, 1.0, 2.0, 3.0, 4.0, 5.0], "step must be in [0, 10)")):
        with pytest.raises(InvalidConfiguration, match=re.escape(words)):
            task._anchor_parts(np.array([bad]))
