"""Door (robosuite, with the spring latch) on a UR5e: turn the handle and pull the door
open past 0.3 rad of hinge (Appendix B).

Configuration xi = (frame_x, frame_y, frame_yaw), the door's world pose as the task's own
UniformRandomSampler draws it (x in [-0.13, -0.11], y in [-0.36, -0.34], yaw in
[-pi/2 - 0.25, -pi/2], measured over 3000 draws); the store pads it as the paper's Door
store does. The pose lives in the MuJoCo model, not in ``mjData``, so it travels with each
episode's simulator state (``_scene_state``). Horizon 300 control steps at 20 Hz (the
scripted expert needs about 150 from a fresh start).

State observation (21): end-effector position (3) and quaternion (4), gripper joints (2),
handle position (3), end-effector-to-handle vector (3), hinge and latch angles (2), frame
x, y and yaw (3), the handle's long axis in the plane (1 as an angle).
Descriptor phi (Table tab:descriptor): frame position (2), frame yaw, hinge angle over
its 0.4 rad range, end-effector-to-handle distance, progress.

The expert is closed loop on the hinge and latch angles. A gripper pointing straight down
at the handle puts the UR5e's forearm over the panel, and the opening door then jams
against it (the naive expert of platform.md); tilting the approach 0.7 rad about the
handle's axis, fingertips towards the door, keeps the wrist and forearm on the robot's
side of the swing.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.tasks.geometry import axis_rotation, mat_to_quat, rotvec, wrap
from diseil_ros.tasks.robot import RobosuiteTask

OPEN_ANGLE = 0.3  # success: hinge past this (robosuite's Door._check_success)
HINGE_RANGE = 0.4
FRAME_Z = 1.1
APPROACH_TILT = 0.7  # rad about the handle axis, fingertips towards the door
UNLATCH_ANGLE = 1.3  # latch rotation at which the expert starts to pull
PRE_GRASP = 0.08  # m back along the gripper axis before closing in
PULL_STEP = 0.02  # m per step along the door's swing


class Door(RobosuiteTask):
    name = "door"
    env_name = "Door"

    def native_ranges(self) -> dict[str, tuple[float, float]]:
        return {"frame_x": (-0.13, -0.11), "frame_y": (-0.36, -0.34),
                "frame_yaw": (-np.pi / 2 - 0.25, -np.pi / 2)}

    # scene ---------------------------------------------------------------------------
    def _bind(self) -> None:
        env = self.env
        model = env.sim.model
        self._frame_body = model.body_name2id(env.door.root_body)
        self._handle_geom = model.geom_name2id("Door_handle")
        self._hinge_joint = model.joint_name2id("Door_hinge")
        self._handle_geoms = [g for g in env.door.contact_geoms if "handle" in g]

    def _scene_state(self) -> np.ndarray:
        model = self.env.sim.model
        pos, quat = model.body_pos[self._frame_body], model.body_quat[self._frame_body]
        return np.array([pos[0], pos[1], 2.0 * np.arctan2(quat[3], quat[0])])

    def _set_scene_state(self, values: np.ndarray) -> None:
        x, y, yaw = (float(v) for v in values)
        model = self.env.sim.model
        model.body_pos[self._frame_body] = [x, y, FRAME_Z]
        model.body_quat[self._frame_body] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]

    def _place(self, config: np.ndarray) -> None:
        self._set_scene_state(config)
        sim, env = self.env.sim, self.env
        for addr in (env.hinge_qpos_addr, env.handle_qpos_addr):
            sim.data.qpos[addr] = 0.0
        for joint in self.env.door.joints:
            sim.data.qvel[sim.model.get_joint_qvel_addr(joint)] = 0.0

    def _angles(self) -> tuple[float, float]:
        """(hinge, latch) angles in rad."""
        qpos = self.env.sim.data.qpos
        return float(qpos[self.env.hinge_qpos_addr]), float(qpos[self.env.handle_qpos_addr])

    def _handle(self) -> tuple[np.ndarray, np.ndarray]:
        """(position of the handle's grip site, world-from-handle rotation)."""
        sim = self.env.sim
        return (self.env._handle_xpos.copy(),
                sim.data.geom_xmat[self._handle_geom].reshape(3, 3).copy())

    def _grasped(self) -> bool:
        return bool(self.env._check_grasp(gripper=self.env.robots[0].gripper,
                                          object_geoms=self._handle_geoms))

    def _success(self) -> bool:
        return self._angles()[0] > OPEN_ANGLE

    def _state_obs(self) -> np.ndarray:
        eef, mat = self._eef()
        handle, handle_mat = self._handle()
        hinge, latch = self._angles()
        frame = self._scene_state()
        return np.concatenate([eef, mat_to_quat(mat), self._gripper_joints(), handle, handle - eef,
                               [hinge, latch], frame,
                               [np.arctan2(handle_mat[1, 0], handle_mat[0, 0])]]).astype(np.float32)

    # descriptor, text ------------------------------------------------------------------
    def descriptor(self, anchor: np.ndarray, t_star: int, episode_length: int) -> np.ndarray:
        self._load(np.asarray(anchor, float)[1 + self.config_length:])
        x, y, yaw = self._scene_state()
        eef, _ = self._eef()
        handle, _ = self._handle()
        return np.array([x, y, yaw, self._angles()[0] / HINGE_RANGE,
                         float(np.linalg.norm(handle - eef)), t_star / max(1, episode_length)])

    def describe_state(self, anchor: np.ndarray) -> str:
        a = np.asarray(anchor, float)
        self._load(a[1 + self.config_length:])
        x, y, yaw = self._scene_state()
        eef, _ = self._eef()
        handle, _ = self._handle()
        hinge, latch = self._angles()
        return (f"frame=({x:.3f},{y:.3f}) yaw={yaw:.2f} hinge={hinge:.3f} latch={latch:.2f} "
                f"gripper=({eef[0]:.3f},{eef[1]:.3f},{eef[2]:.3f}) "
                f"handle_dist={np.linalg.norm(handle - eef):.3f} grasped={self._grasped()} "
                f"t={int(a[0])}")

    # expert ----------------------------------------------------------------------------
    def _grasp_pose(self, handle_mat: np.ndarray) -> np.ndarray:
        """The gripper orientation that closes on the handle bar: fingers across the bar,
        tilted APPROACH_TILT about its axis with the fingertips towards the door."""
        out = handle_mat[:, 1].copy()
        out[2] = 0.0
        out /= np.linalg.norm(out)
        if out[1] < 0:  # the panel's normal towards the robot (which stands at +y of it)
            out = -out
        bar = np.cross(out, [0.0, 0.0, 1.0])
        down = np.array([0.0, 0.0, -1.0])
        level = np.stack([out, np.cross(down, out), down], axis=1)
        tilt = axis_rotation(bar, APPROACH_TILT)
        if (tilt @ down) @ out > 0:
            tilt = axis_rotation(bar, -APPROACH_TILT)
        return tilt @ level

    def _expert(self) -> np.ndarray:
        """Approach the handle along the tilted gripper axis, close, press the handle down
        until the latch clears, then pull along the door's swing (tangent to the circle
        about the hinge) while holding it down. Every phase is read off the state, so the
        expert takes over from any anchored state: a gripper that lost the handle opens,
        backs off to the pre-grasp point and grasps it again wherever the door now is."""
        eef, mat = self._eef()
        handle, handle_mat = self._handle()
        hinge, latch = self._angles()
        want = self._grasp_pose(handle_mat)
        axis = want[:, 2]
        action = np.zeros(7)
        rotation = rotvec(want @ mat.T)
        if self._grasped():
            action[6] = 1.0
            if abs(latch) < UNLATCH_ANGLE and hinge < 0.02:
                target = eef + np.array([0.0, 0.0, -0.02])  # press the handle down
            else:
                centre = self.env.sim.data.xanchor[self._hinge_joint]
                radius = handle - centre
                tangent = np.array([-radius[1], radius[0], 0.0])
                tangent *= np.sign(tangent[1]) / np.linalg.norm(tangent)  # opens towards +y
                press = -0.02 if abs(latch) < UNLATCH_ANGLE + 0.1 else -0.005  # keep it down
                target = eef + PULL_STEP * tangent + np.array([0.0, 0.0, press])
            # the handle sets the wrist's pitch now; its yaw follows the swinging panel so
            # the fingers stay square to the bar
            fingers = mat[:, 0]
            rotation = np.array([0.0, 0.0, wrap(np.arctan2(want[1, 0], want[0, 0])
                                                - np.arctan2(fingers[1], fingers[0]), 2 * np.pi)])
        else:
            offset = eef - handle
            along = float(offset @ -axis)  # how far back along the approach axis
            lateral = float(np.linalg.norm(offset + along * axis))
            aligned = np.linalg.norm(rotation) < 0.1
            if aligned and lateral < 0.012 and along < 0.01:
                action[6], target = 1.0, eef  # at the grasp point: close
            elif aligned and lateral < 0.015 and along < PRE_GRASP + 0.01:
                action[6], target = -1.0, handle  # on the approach line: move in
            else:
                action[6], target = -1.0, handle - PRE_GRASP * axis
        action[:3] = np.clip((target - eef) / 0.05 * 1.5, -1.0, 1.0)
        action[3:6] = np.clip(rotation / 0.5 * 1.5, -1.0, 1.0)
        return action
