"""Keyboard teleoperation of a robot task's end effector, in the spirit of robosuite's
keyboard device: held keys set the OSC_POSE deltas of the next control step, the space bar
toggles the gripper.

Directions are as seen in the station's picture (robosuite's ``agentview`` camera, which
looks at the robot from in front of the table): w moves the gripper away from the camera,
s toward it, a left, d right, r up, f down; q/e turn it about the vertical, z/x and t/g
tilt it; h holds still (time passes, the arm keeps its place). The simulator advances
only while a key is held (and for a few steps after a gripper toggle, so the fingers close
or open): a person can stop and think, and a step is never taken on their behalf.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# GridWorld's actions (tasks/gridworld.py MOVES): up, down, left, right.
GRID_KEYS = {"ArrowUp": 0, "w": 0, "ArrowDown": 1, "s": 1, "ArrowLeft": 2, "a": 2,
             "ArrowRight": 3, "d": 3}
GRID_CONTROLS = "arrow keys or WASD move the agent one cell"


def grid_action(key: str) -> int | None:
    """The GridWorld move of a key as the browser names it; a letter counts whatever the
    case (Shift or Caps Lock held), an arrow only by its own name."""
    return GRID_KEYS.get(key, GRID_KEYS.get(key.lower()) if len(key) == 1 else None)


# key -> (action component, sign); the agentview camera sits on +x looking toward -x, so
# "away from the camera" is -x and the picture's right is +y
MOTION_KEYS: dict[str, tuple[int, float]] = {
    "w": (0, -1.0), "s": (0, 1.0), "a": (1, -1.0), "d": (1, 1.0), "r": (2, 1.0), "f": (2, -1.0),
    "z": (3, 1.0), "x": (3, -1.0), "t": (4, 1.0), "g": (4, -1.0), "q": (5, 1.0), "e": (5, -1.0),
}
STILL_KEY = "h"
GRIPPER_KEY = " "
TRANSLATION_SPEED = 0.15  # of the controller's full delta per step (0.05 m): 15 cm/s at 20 Hz
ROTATION_SPEED = 0.1  # of its full turn per step (0.5 rad): 1 rad/s at 20 Hz
SETTLE_STEPS = 10  # steps run after a gripper toggle with no key held: 0.5 s at 20 Hz
CONTROLS = ("w/s away from / toward the camera, a/d left / right, r/f up / down, "
            "q/e turn, z/x and t/g tilt, h holds still, space opens or closes the gripper; "
            "the robot moves while a key is held")


@dataclass
class Teleop:
    """One person's keyboard state for a continuous-action task of ``width`` values per
    action (6 pose deltas, and a gripper command when ``width`` is 7)."""

    width: int
    held: set[str] = field(default_factory=set)
    gripper_closed: bool = False
    settle: int = 0

    def hold(self, keys: list[str]) -> None:
        """The keys now held down (the page sends the whole set on every change)."""
        self.held = {k.lower() for k in keys if k.lower() in MOTION_KEYS or k.lower() == STILL_KEY}

    def toggle_gripper(self) -> None:
        if self.width >= 7:
            self.gripper_closed = not self.gripper_closed
            self.settle = SETTLE_STEPS

    def release(self) -> None:
        """The page lost focus, or a demonstration ended: nothing is held any more."""
        self.held.clear()
        self.settle = 0

    def new_demonstration(self) -> None:
        self.release()
        self.gripper_closed = False

    @property
    def moving(self) -> bool:
        """Whether the next step should be taken now."""
        return bool(self.held) or self.settle > 0

    def action(self) -> np.ndarray:
        """(width,) the next step's action in [-1, 1]; counts down the settle steps."""
        out = np.zeros(self.width)
        for key in self.held - {STILL_KEY}:
            index, sign = MOTION_KEYS[key]
            if index < min(6, self.width):
                out[index] += sign * (TRANSLATION_SPEED if index < 3 else ROTATION_SPEED)
        if self.width >= 7:
            out[6] = 1.0 if self.gripper_closed else -1.0
        if self.settle > 0 and not self.held:
            self.settle -= 1
        return np.clip(out, -1.0, 1.0)


POINTER_CONTROLS = ("hold the mouse button down on the picture: the pusher goes where the "
                    "pointer is; let go to pause (the simulator waits)")


@dataclass
class PointerTeleop:
    """One person's mouse for a task whose action is a target position in the picture
    (Push-T: where the pusher's PD loop drives it), in the spirit of gym-pusht's own mouse
    teleop. While the button is held on the picture each step takes the pointer as its
    target; released, no step is taken."""

    width: int = 2
    pointer: tuple[float, float] | None = None  # (x, y) in [0, 1] of the picture, while held
    gripper_closed: bool = False  # no gripper; kept for the station's status line

    def point(self, x: float, y: float, down: bool) -> None:
        """The pointer at (x, y) of the picture (0..1 from its left and top edges)."""
        if not (np.isfinite(x) and np.isfinite(y) and 0.0 <= x <= 1.0 and 0.0 <= y <= 1.0):
            raise ValueError("a pointer position is two numbers in [0, 1]")
        self.pointer = (float(x), float(y)) if down else None

    def hold(self, keys: list[str]) -> None:
        """Keys do nothing here (the page sends none for a pointer task)."""

    def toggle_gripper(self) -> None:
        """No gripper."""

    def release(self) -> None:
        self.pointer = None

    def new_demonstration(self) -> None:
        self.release()

    @property
    def moving(self) -> bool:
        return self.pointer is not None

    def action(self) -> np.ndarray:
        """(2,) the target as the task's action, (2 x - 1, 2 y - 1): the picture spans the
        task's whole [-1, 1] action range, x to the right and y down (gym-pusht draws its
        arena with y growing downward)."""
        if self.pointer is None:
            raise RuntimeError("no step is taken while the pointer is up")
        return np.clip(2.0 * np.asarray(self.pointer) - 1.0, -1.0, 1.0)
