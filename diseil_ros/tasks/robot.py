"""RoboSuite tasks (robosuite 1.5.2, mujoco 3.3.7, UR5e, headless) behind the batched Task
interface.

One simulator instance serves a whole batch: each episode's full MuJoCo state (time, qpos,
qvel) lives in the batch state, and stepping an episode writes its state into the
simulator, steps it, and reads it back. The OSC_POSE controller takes deltas and recomputes
its goal from the current pose at every step, so the MuJoCo state (plus the task's own
state, e.g. Wipe's markers, and the configuration a reset placed) is all an episode is:
what an anchor saves and a SELECT restores. Rendering uses the settings that made cameras
about 8x faster here (no reflections or shadows, ``offsamples = 0``, an 84x84 buffer), and
``hard_reset=False`` with no initialisation noise so that a configuration fixes the start.

Anchor / privileged state: (t, *config, *simulator state), the simulator state being the
MuJoCo state, the solver warm start, the grippers' commands and the task's own state that
MuJoCo keeps outside ``mjData`` (the door's pose, Wipe's markers; see ``_load``).
"""
from __future__ import annotations

import os
from abc import abstractmethod
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from diseil_ros.constraints import ConstraintStore
from diseil_ros.tasks.base import InvalidConfiguration, SimulatedState, SimulatorAnchors, Task

CAMERA = "agentview"
IMAGE_SIZE = 84  # the policy's camera observation
FRAME_SIZE = 256  # the frames shown to the vision-language model


def make_robosuite_env(env_name: str, horizon: int):
    """A headless UR5e environment, reset once."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import robosuite as suite

    env = suite.make(env_name, robots="UR5e", has_renderer=False,
                     has_offscreen_renderer=False, use_camera_obs=False,
                     render_camera=CAMERA, hard_reset=False, control_freq=20, horizon=horizon,
                     ignore_done=True, initialization_noise=None, reward_shaping=False,
                     seed=0)
    env.reset()
    return env


def add_render_context(env) -> None:
    """The fast render settings and our own offscreen context, made after them so its
    framebuffer is small and plain. An OpenGL context is current in the thread that made
    it only: make it, and render, on one thread (``RobosuiteTask._camera``)."""
    from robosuite.utils.binding_utils import MjRenderContextOffscreen

    model = env.sim.model
    model.vis.quality.offsamples = 0
    model.vis.quality.shadowsize = 0
    model.mat_reflectance[:] = 0.0
    model.light_castshadow[:] = 0
    context = MjRenderContextOffscreen(env.sim, device_id=env.render_gpu_device_id,
                                       max_width=FRAME_SIZE, max_height=FRAME_SIZE)
    env.sim.add_render_context(context)
    context.vopt.geomgroup[0] = 0


@dataclass
class RobotState(SimulatedState):  # sim: the flattened MuJoCo state
    pass


class RobosuiteTask(SimulatorAnchors, Task[RobotState]):
    """Subclasses name the environment and implement placement, observation, descriptor
    and expert on one simulator state at a time."""

    env_name: str
    action_kind = "continuous"
    n_actions = 0
    observation_kinds = ("state", "image")

    def __init__(self, store: ConstraintStore, cameras: bool = False) -> None:
        super().__init__(store)
        self.horizon = int(self.store.node("succ").properties["horizon"])
        self.cameras = cameras
        self._renderer: ThreadPoolExecutor | None = None  # the one thread that renders
        self._env = None

    # the simulator ---------------------------------------------------------------------
    @property
    def env(self):
        if self._env is None:
            self._env = self._make_env()
        return self._env

    def _make_env(self):
        env = make_robosuite_env(self.env_name, 10 * self.horizon)
        self._env = env
        self._bind()
        self.home_mujoco = env.sim.get_state().flatten()
        for gripper in self._grippers():  # its steady-state command shape, zeroed
            shape = np.shape(gripper.format_action(np.zeros(gripper.dof)))
            gripper.current_action = np.zeros(shape)
        self.home = self._save()
        return env

    def _bind(self) -> None:
        """Look up the task's bodies, joints and geoms in the simulator just made."""

    @property
    def sim_width(self) -> int:
        self.env  # noqa: B018 - builds the simulator and its home state
        return len(self.home)

    @property
    def action_dim(self) -> int:
        return int(self.env.action_dim)

    def _eef(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, world-from-gripper rotation) of the end-effector site."""
        sim = self.env.sim
        site = self.env.robots[0].eef_site_id["right"]
        return sim.data.site_xpos[site].copy(), sim.data.site_xmat[site].reshape(3, 3).copy()

    def _gripper_joints(self) -> np.ndarray:
        """The first two gripper joint positions (the driver joints)."""
        robot = self.env.robots[0]
        return self.env.sim.data.qpos[robot._ref_gripper_joint_pos_indexes["right"]][:2].copy()

    def _grippers(self) -> list:
        return list(self.env.robots[0].gripper.values())

    def _controllers(self) -> list:
        """robosuite's part controllers (arm, gripper). Each caches the robot's kinematics
        (reference pose, Jacobians, mass matrix) and refreshes them only when flagged, so
        after a state is written in, the first step would otherwise plan from the state the
        controller last saw (the home state at the first step after ``suite.make``)."""
        return list(self.env.robots[0].part_controllers.values())

    def _load(self, sim_state: np.ndarray) -> None:
        """Write one episode into the simulator: the MuJoCo state (time, qpos, qvel), the
        solver's warm start, and each gripper's rate-limited command (robosuite keeps it
        between steps), so that stepping is a function of this vector alone."""
        sim = self.env.sim
        s = np.asarray(sim_state, float)
        n, nv = len(self.home_mujoco), sim.model.nv
        sim.set_state_from_flattened(s[:n])
        sim.data.qacc_warmstart[:] = s[n:n + nv]
        offset = n + nv
        for gripper in self._grippers():
            size = len(gripper.current_action)
            gripper.current_action = s[offset:offset + size].copy()
            offset += size
        self._set_scene_state(s[offset:])
        sim.forward()
        for controller in self._controllers():
            controller.new_update = True  # its cached kinematics belong to another state

    def _save(self) -> np.ndarray:
        sim = self.env.sim
        return np.concatenate([sim.get_state().flatten(), sim.data.qacc_warmstart,
                               *[g.current_action for g in self._grippers()],
                               self._scene_state()]).astype(float)

    def _scene_state(self) -> np.ndarray:
        """Task state the MuJoCo state does not hold (model-side poses, task counters)."""
        return np.zeros(0)

    def _set_scene_state(self, values: np.ndarray) -> None:
        """Write back what ``_scene_state`` returned."""

    @abstractmethod
    def _place(self, config: np.ndarray) -> None:
        """Put the scene in ``config`` (the simulator holds the home state)."""

    @abstractmethod
    def _success(self) -> bool: ...

    @abstractmethod
    def _state_obs(self) -> np.ndarray: ...

    @abstractmethod
    def _expert(self) -> np.ndarray:
        """The scripted expert's action at the simulator's current state (closed loop)."""

    # configurations --------------------------------------------------------------------
    def native_ranges(self) -> dict[str, tuple[float, float]]:
        """The task's own reset distribution (the store's workspace is this, padded)."""
        return self.workspace()

    def sample_configs(self, rng: np.random.Generator, n: int,
                       exclude: set[tuple[float, ...]] | None = None) -> np.ndarray:
        """n starts drawn uniformly from the native ranges (rounded to 1e-6), none in
        ``exclude`` (a start that lands in it is drawn again)."""
        ranges = list(self.native_ranges().values())

        def draw(count: int) -> np.ndarray:
            return np.round(np.stack([rng.uniform(lo, hi, count) for lo, hi in ranges], axis=1), 6)

        out = draw(n)
        while exclude and (hits := [i for i, c in enumerate(out) if self.layout_key(c) in exclude]):
            out[hits] = draw(len(hits))
        return out

    # the batched interface ---------------------------------------------------------------
    def reset(self, configs: np.ndarray) -> RobotState:
        arr = self.validate(configs)
        env = self.env
        sims = []
        for config in arr:
            self._load(self.home)
            self._place(config)
            env.sim.data.qacc_warmstart[:] = 0.0  # a start must not depend on what came before
            env.sim.forward()
            sims.append(self._save())
        b = len(arr)
        return RobotState(t=np.zeros(b, np.int64), done=np.zeros(b, bool), success=np.zeros(b, bool),
                          config=arr.copy(), sim=np.stack(sims))

    def step(self, state: RobotState, actions: np.ndarray, ignore_horizon: bool = False) -> RobotState:
        acts = np.asarray(actions, float).reshape(state.batch, -1)
        sim, t = state.sim.copy(), state.t.copy()
        done, success = state.done.copy(), state.success.copy()
        for i in np.flatnonzero(~state.done):
            self._load(sim[i])
            self.env.step(np.clip(acts[i], -1.0, 1.0))
            sim[i] = self._save()
            t[i] += 1
            success[i] = self._success()
            done[i] = success[i] or (not ignore_horizon and t[i] >= self.horizon)
        return RobotState(t=t, done=done, success=success, config=state.config.copy(), sim=sim)

    def observation_shape(self, kind: str) -> tuple[int, ...]:
        if kind == "state":
            return (len(self._probe_state_obs()),)
        if kind == "image":
            return (3, IMAGE_SIZE, IMAGE_SIZE)
        raise ValueError(f"unknown observation kind {kind!r}; use one of {self.observation_kinds}")

    def _probe_state_obs(self) -> np.ndarray:
        self.env  # noqa: B018 - builds the simulator and its home state
        self._load(self.home)
        return self._state_obs()

    def observe(self, state: RobotState, kind: str) -> np.ndarray:
        out = []
        for i in range(state.batch):
            self._load(state.sim[i])
            if kind == "state":
                out.append(self._state_obs())
            elif kind == "image":
                out.append(self._camera()[::-1].transpose(2, 0, 1))
            else:
                raise ValueError(f"unknown observation kind {kind!r}")
        return np.stack(out)

    def _camera(self, size: int = IMAGE_SIZE) -> np.ndarray:
        """The camera's picture of the simulator's current state, rendered on the task's
        render thread (whatever thread asks: a node's callbacks run on several)."""
        if not self.cameras:
            raise RuntimeError(f"{self.name} was made without cameras (cameras=True renders)")
        env = self.env
        if self._renderer is None:
            self._renderer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="render")
            self._renderer.submit(add_render_context, env).result()
        return self._renderer.submit(env.sim.render, camera_name=CAMERA, width=size,
                                     height=size).result()

    def simplify_for_live_view(self) -> None:
        """Draw the arm with its collision shapes instead of its detailed visual meshes
        (about 390,000 vertices, which Mesa's software renderer takes most of a frame's time
        over): a live view at twice the rate, that looks the same from the front camera. For
        a task instance that only renders (the teacher station's); observations and frames
        of any other instance are unchanged."""
        import mujoco

        model = self.env.sim.model._model
        for g in range(model.ngeom):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            mesh = model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
            if mesh and model.geom_group[g] == 1 and model.mesh_vertnum[model.geom_dataid[g]] > 5000:
                model.geom_group[g] = 3  # hidden: the renderer's settings draw group 1
            elif name.startswith(("robot0_", "fixed_mount0_")) and model.geom_group[g] == 0:
                model.geom_group[g] = 1
                model.geom_rgba[g] = (0.6, 0.6, 0.62, 1.0)

    def restore(self, anchors: np.ndarray) -> RobotState:
        t, config, sim = self._anchor_parts(anchors)
        success = np.zeros(len(t), bool)
        for i in range(len(t)):
            self._load(sim[i])
            success[i] = self._success()
        if success.any():
            raise InvalidConfiguration("an anchor's task is already solved")
        return RobotState(t=t, done=np.zeros(len(t), bool), success=success, config=config, sim=sim)

    def expert_actions_at(self, anchors: np.ndarray) -> np.ndarray:
        out = []
        for a in self._anchor_rows(anchors):
            self._load(a[1 + self.config_length:])
            out.append(self._expert())
        return np.stack(out)

    def expert_actions(self, state: RobotState) -> np.ndarray:
        out = []
        for i in range(state.batch):
            self._load(state.sim[i])
            out.append(self._expert())
        return np.stack(out)

    def render_frames(self, anchors: np.ndarray, size: int = FRAME_SIZE) -> np.ndarray:
        arr = np.atleast_2d(np.asarray(anchors, float))
        frames = []
        for a in arr:
            self._load(a[1 + self.config_length:])
            frames.append(self._camera(size)[::-1].copy())
        return np.stack(frames)
