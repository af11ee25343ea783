import numpy as np

from diseil_ros.station.teleop import SETTLE_STEPS, TRANSLATION_SPEED, Teleop


def test_held_keys_set_the_pose_deltas_and_space_the_gripper():
    teleop = Teleop(7)
    assert not teleop.moving
    teleop.hold(["w", "R", "ArrowUp"])  # not a teleop key: ignored; keys are case-blind
    assert teleop.moving and teleop.held == {"w", "r"}
    action = teleop.action()
    assert np.allclose(action, [-TRANSLATION_SPEED, 0, TRANSLATION_SPEED, 0, 0, 0, -1.0])
    teleop.hold(["w", "s"])  # opposite keys cancel
    assert np.allclose(teleop.action()[:6], 0.0)
    teleop.hold([])
    teleop.toggle_gripper()
    assert teleop.gripper_closed and teleop.moving  # the fingers get steps to close
    for _ in range(SETTLE_STEPS):
        assert teleop.action()[6] == 1.0
    assert not teleop.moving
    teleop.hold(["h"])  # hold still: time passes, nothing moves
    assert teleop.moving and np.allclose(teleop.action()[:6], 0.0)
    teleop.new_demonstration()
    assert not teleop.moving and not teleop.gripper_closed


def test_a_task_without_a_gripper_gets_six_values():
    teleop = Teleop(6)
    teleop.toggle_gripper()
    assert not teleop.moving
    teleop.hold(["q"])
    assert teleop.action().shape == (6,) and teleop.action()[5] > 0
