import numpy as np
import pytest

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


def test_the_pointer_is_the_pushers_target_while_the_button_is_held():
    from diseil_ros.station.teleop import PointerTeleop

    teleop = PointerTeleop()
    assert not teleop.moving
    teleop.point(0.25, 0.75, down=True)  # a quarter from the left, three quarters down
    assert teleop.moving
    np.testing.assert_allclose(teleop.action(), [-0.5, 0.5])  # target (128, 384) px of 512
    teleop.point(0.25, 0.75, down=False)
    assert not teleop.moving
    for bad in ((1.5, 0.5), (float("nan"), 0.5), (0.5, -0.1)):
        with pytest.raises(ValueError, match="in \\[0, 1\\]"):
            teleop.point(*bad, down=True)
    teleop.point(0.5, 0.5, down=True)
    teleop.new_demonstration()
    assert not teleop.moving


def test_grid_keys_are_moves_whatever_the_case():
    from diseil_ros.station.teleop import grid_action

    assert [grid_action(k) for k in ("w", "W", "s", "S", "a", "A", "d", "D")] == \
        [0, 0, 1, 1, 2, 2, 3, 3]
    assert [grid_action(k) for k in ("ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight")] == \
        [0, 1, 2, 3]
    assert grid_action("Shift") is None and grid_action("arrowup") is None
    assert grid_action("x") is None
