"""What every task shares: validate() checks each distinct configuration once."""
import numpy as np
import pytest

from diseil_ros.tasks import InvalidConfiguration, make_task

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
