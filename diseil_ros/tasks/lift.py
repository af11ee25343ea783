"""Lift (robosuite) on a UR5e: grasp the cube and raise it 4 cm (Appendix B).

Configuration xi = (cube_x, cube_y, cube_yaw), the cube's pose on the table, as the task's
own UniformRandomSampler draws it (x, y in [-0.03, 0.03] m, yaw uniform); the store pads
the position range by 1 cm. Horizon 150 control steps at 20 Hz (the scripted expert needs
about 60 from a fresh start). State observation (19): end-effector position (3) and
quaternion (4), gripper joint positions (2 of the driver joints), cube position (3) and
quaternion (4), gripper-to-cube vector (3). Descriptor phi (Table tab:descriptor): cube
planar position (2), progress, gripper-to-cube distance, gripper height above the table,
grasp indicator.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.tasks.geometry import mat_to_quat, rot_z, rotvec, wrap, yaw_of
from diseil_ros.tasks.robot import RobosuiteTask

TABLE_Z = 0.8
LIFT_HEIGHT = 0.04


class Lift(RobosuiteTask):
    name = "lift"
    env_name = "Lift"

    def native_ranges(self) -> dict[str, tuple[float, float]]:
        return {"cube_x": (-0.03, 0.03), "cube_y": (-0.03, 0.03), "cube_yaw": (-np.pi, np.pi)}

    # scene --------------------------------------------------------------------------
    def _cube(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, quaternion xyzw) of the cube."""
        sim = self.env.sim
        body = sim.model.body_name2id(self.env.cube.root_body)
        wxyz = sim.data.body_xquat[body]
        return sim.data.body_xpos[body].copy(), np.r_[wxyz[1:], wxyz[0]]

    def _grasped(self) -> bool:
        return bool(self.env._check_grasp(gripper=self.env.robots[0].gripper,
                                          object_geoms=self.env.cube))

    def _place(self, config: np.ndarray) -> None:
        x, y, yaw = (float(v) for v in config)
        sim = self.env.sim
        addr = sim.model.get_joint_qpos_addr(self.env.cube.joints[0])
        half = float(self.env.cube.size[2])
        sim.data.qpos[addr[0]:addr[1]] = [x, y, TABLE_Z + half, np.cos(yaw / 2), 0.0, 0.0,
                                          np.sin(yaw / 2)]
        vaddr = sim.model.get_joint_qvel_addr(self.env.cube.joints[0])
        sim.data.qvel[vaddr[0]:vaddr[1]] = 0.0

    def _success(self) -> bool:
        return bool(self._cube()[0][2] > TABLE_Z + LIFT_HEIGHT)

    def _state_obs(self) -> np.ndarray:
        cube, cube_q = self._cube()
        eef, mat = self._eef()
        return np.concatenate([eef, mat_to_quat(mat), self._gripper_joints(), cube, cube_q,
                               cube - eef]).astype(np.float32)

    # descriptor, text, expert -----------------------------------------------------------
    def descriptor(self, anchor: np.ndarray, t_star: int, episode_length: int) -> np.ndarray:
        self._load(np.asarray(anchor, float)[1 + self.config_length:])
        cube, _ = self._cube()
        eef, _ = self._eef()
        return np.array([cube[0], cube[1], t_star / max(1, episode_length),
                         float(np.linalg.norm(cube - eef)), eef[2] - TABLE_Z,
                         float(self._grasped())])

    def describe_state(self, anchor: np.ndarray) -> str:
        a = np.asarray(anchor, float)
        self._load(a[1 + self.config_length:])
        cube, q = self._cube()
        eef, _ = self._eef()
        return (f"cube=({cube[0]:.3f},{cube[1]:.3f},{cube[2]:.3f}) yaw={yaw_of(q):.2f} "
                f"gripper=({eef[0]:.3f},{eef[1]:.3f},{eef[2]:.3f}) grasped={self._grasped()} "
                f"t={int(a[0])}")

    def _expert(self) -> np.ndarray:
        """Above the cube, pointing down and yaw-aligned to a face; descend; close; lift.
        Closed loop on the state, so it takes over from any anchored state (a perturbed
        gripper is turned back to pointing down) as well as from a fresh start."""
        cube, cube_q = self._cube()
        eef, mat = self._eef()
        action = np.zeros(7)
        if self._grasped():
            action[2], action[6] = 1.0, 1.0
            return action
        offset = cube[:2] - eef[:2]
        eef_yaw = float(np.arctan2(mat[1, 0], mat[0, 0]))
        target_yaw = eef_yaw + wrap(yaw_of(cube_q) - eef_yaw, np.pi / 2)  # the nearest face
        rotation = rotvec(rot_z(target_yaw) @ self._down() @ mat.T)  # also undoes roll, pitch
        if np.linalg.norm(offset) < 0.01 and eef[2] - cube[2] < 0.01:
            action[6] = 1.0  # at the cube: close and hold
            return action
        aligned = np.linalg.norm(offset) < 0.015 and np.linalg.norm(rotation) < 0.08
        target = np.r_[cube[:2], cube[2] - 0.005 if aligned else cube[2] + 0.08]
        action[:3] = np.clip((target - eef) / 0.05 * 1.5, -1.0, 1.0)
        action[3:6] = np.clip(rotation / 0.5 * 1.5, -1.0, 1.0)
        action[6] = -1.0
        return action

    def _make_env(self):
        env = super()._make_env()
        _, mat = self._eef()  # the simulator holds the home state here
        self._down_mat = rot_z(-float(np.arctan2(mat[1, 0], mat[0, 0]))) @ mat
        return env

    def _down(self) -> np.ndarray:
        """The home gripper orientation (pointing down) with its yaw removed."""
        self.env  # noqa: B018 - builds the simulator (and this matrix) on first use
        return self._down_mat
