"""Push-T (gym-pusht 0.1.8, the pymunk implementation Diffusion Policy and LeRobot use):
push a T-shaped block into a fixed goal pose with a round pusher (Appendix B).

Configuration xi = (block_x, block_y, block_theta, agent_x, agent_y): the block's pose
(its body origin, the middle of the bar's top edge, in px of the 512 x 512 arena, and its
angle) and the pusher's start. Two variants differ only in their store: ``pusht`` draws the
paper's starts (ManiSkill3 PushT-v1's, mapped through the goal's frame: the store's Spawn
node holds the box the T's centre of mass is drawn in, at any angle, and the pusher's fixed
start; ``config/constraints/pusht.json``), ``pusht_full`` draws uniformly over its store's
workspace (gym-pusht's own sampler, the block narrowed to where the expert is reliable;
``pusht_full.json``). Both keep the pusher clear of the block.

One pymunk space serves the whole batch. Each control step rebuilds it (gym-pusht's
``_setup``) from the episode's state vector, steps it (gym-pusht's own ``step``: ten 10 ms
PD substeps) and reads the state back, so an episode is a function of that vector alone
and an anchor restores it exactly (pymunk's cached contacts never carry over).

- Action (2): the pusher's target position, (target - 256) / 256 in [-1, 1].
- State observation (6): pusher position and block position, (p - 256) / 256, and the
  block's sin theta, cos theta.
- Image observation: the rendered top view at 96 x 96 (Diffusion Policy's size).
- Success: goal coverage (area of the block inside the goal pose over the goal's area)
  above the store's threshold, 0.90 (ManiSkill3 PushT-v1's; gym-pusht's own is 0.95).
- Descriptor phi (Table tab:descriptor): block position (2, / 512), sin psi, cos psi,
  progress, pusher-to-block distance (/ 512, to the block's centre of gravity).
- Privileged state / anchor: (t, *config, pusher x, y, vx, vy, block x, y, theta, vx, vy,
  omega).
"""
from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import numpy as np

from diseil_ros.constraints import ConstraintStore
from diseil_ros.tasks.base import InvalidConfiguration, SimulatedState, SimulatorAnchors, Task
from diseil_ros.tasks.pusht_expert import CENTRE_OF_GRAVITY, PushPlanner, to_world

ARENA_CENTRE = 256.0
IMAGE_SIZE = 96
FRAME_SIZE = 256  # the frames shown to the vision-language model and the teacher
SIM_WIDTH = 10
ROUNDING = np.array([100.0, 100.0, 10_000.0, 100.0, 100.0])  # 0.01 px, 1e-4 rad


def make_pusht_env(size: int = IMAGE_SIZE):
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # pygame's banner on stdout
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pygame's pkg_resources notice
        from gym_pusht.envs.pusht import PushTEnv
    return PushTEnv(obs_type="state", render_mode="rgb_array", observation_width=size,
                    observation_height=size, visualization_width=FRAME_SIZE,
                    visualization_height=FRAME_SIZE)


@dataclass
class PushTState(SimulatedState):  # config (B, 5), sim (B, 10)
    coverage: np.ndarray  # (B,)


class PushT(SimulatorAnchors, Task[PushTState]):
    sim_width = SIM_WIDTH
    name = "pusht"  # or pusht_full: the store's task name, set per variant
    action_kind = "continuous"
    n_actions = 0
    observation_kinds = ("state", "image")
    action_dim = 2  # type: ignore[misc]
    state_observation_bound = 2.0
    teleop_kind = "pointer"  # the station's mouse sets the pusher's target
    action_origin = (0, 1)  # the pusher's position, (p - 256) / 256 like the action

    def __init__(self, store: ConstraintStore, cameras: bool = False) -> None:
        super().__init__(store)
        self.name = store.metadata.task
        succ = self.store.node("succ").properties
        self.horizon = int(succ["horizon"])
        self.success_coverage = float(succ["coverage"])
        self.goal_pose = np.asarray(succ["goal_pose"], float)
        self.cameras = cameras  # Push-T always renders; kept for the factory's signature
        self.env = make_pusht_env()
        self.env.success_threshold = self.success_coverage
        self.env._setup()
        self.env.goal_pose = self.goal_pose.copy()
        self.planner = PushPlanner(self.goal_pose, self._planning_space)

    # the simulator ---------------------------------------------------------------------
    def _load(self, sim: np.ndarray) -> None:
        env = self.env
        env._setup()
        env.goal_pose = self.goal_pose.copy()
        env._last_action = None  # gym-pusht draws it on visualised frames
        s = np.asarray(sim, float)
        env.agent.position, env.agent.velocity = (s[0], s[1]), (s[2], s[3])
        env.block.angle = s[6]  # before the position: the angle turns about the centre of gravity
        env.block.position, env.block.velocity = (s[4], s[5]), (s[7], s[8])
        env.block.angular_velocity = s[9]
        env.space.reindex_shapes_for_body(env.agent)  # the shapes' cached poses, for drawing
        env.space.reindex_shapes_for_body(env.block)

    def _save(self) -> np.ndarray:
        a, b = self.env.agent, self.env.block
        return np.array([a.position[0], a.position[1], a.velocity[0], a.velocity[1],
                         b.position[0], b.position[1], b.angle, b.velocity[0], b.velocity[1],
                         b.angular_velocity], float)

    def _planning_space(self):
        """A fresh space for the expert's look-ahead, and a step of the PD-driven physics."""
        from pymunk.vec2d import Vec2d

        env = self._planner_env = getattr(self, "_planner_env", None) or make_pusht_env()
        env._setup()
        agent, block = env.agent, env.block

        def physics(target: np.ndarray) -> None:
            goal = Vec2d(float(target[0]), float(target[1]))
            for _ in range(10):
                agent.velocity += (env.k_p * (goal - agent.position)
                                   + env.k_v * (Vec2d(0, 0) - agent.velocity)) * env.dt
                env.space.step(env.dt)

        return env.space, agent, block, physics

    def _start_sim(self, config: np.ndarray) -> np.ndarray:
        bx, by, theta, ax, ay = (float(v) for v in config)
        return np.array([ax, ay, 0.0, 0.0, bx, by, theta, 0.0, 0.0, 0.0])

    def _coverage(self) -> float:
        return float(self.env._get_coverage())

    # configurations --------------------------------------------------------------------
    def sample_configs(self, rng: np.random.Generator, n: int,
                       exclude: set[tuple[float, ...]] | None = None) -> np.ndarray:
        """n starts from the variant's start distribution (rounded to 0.01 px / 1e-4 rad),
        each passing the store's checks and none in ``exclude``; a start that fails is drawn
        again. With a Spawn node (the paper's variant) that is its box, any angle and the
        fixed pusher; without one, uniform over the store's workspace."""
        out = np.zeros((0, self.config_length))
        while len(out) < n:
            draw = self._draw(rng, 2 * (n - len(out)) + 8)
            draw = np.round(draw * ROUNDING) / ROUNDING
            ok = [c for c in draw if self.checker.check(c) is None
                  and not (exclude and self.layout_key(c) in exclude)]
            out = np.concatenate([out, np.array(ok).reshape(-1, self.config_length)])
        return out[:n]

    def _draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        spawns = self.store.nodes_of("Spawn")
        if not spawns:
            return np.stack([rng.uniform(lo, hi, n) for lo, hi in self.workspace().values()], 1)
        props = spawns[0].properties
        edges = np.asarray(props["centre_edges"], float)
        centres = np.asarray(props["centre_corner"], float) + rng.uniform(0.0, 1.0, (n, 2)) @ edges
        theta_lo, theta_hi = (float(v) for v in props["block_theta"])
        theta = rng.uniform(theta_lo, theta_hi, n)
        c, s = np.cos(theta), np.sin(theta)
        ox, oy = props["centre_in_block"]
        # the centre is (ox, oy) in the block's frame (to_world's rotation), so the origin is
        origin = centres - np.stack([c * ox - s * oy, s * ox + c * oy], 1)
        agent = np.broadcast_to(np.asarray(props["agent_start"], float), (n, 2))
        return np.column_stack([origin, theta, agent])

    # the batched interface ---------------------------------------------------------------
    def reset(self, configs: np.ndarray) -> PushTState:
        arr = self.validate(configs)
        sims = np.stack([self._start_sim(c) for c in arr])
        coverage = np.zeros(len(arr))
        for i, sim in enumerate(sims):
            self._load(sim)
            coverage[i] = self._coverage()
        b = len(arr)
        return PushTState(t=np.zeros(b, np.int64), done=np.zeros(b, bool),
                          success=coverage > self.success_coverage, config=arr.copy(), sim=sims,
                          coverage=coverage)

    def step(self, state: PushTState, actions: np.ndarray, ignore_horizon: bool = False) -> PushTState:
        acts = np.asarray(actions, float).reshape(state.batch, -1)
        sim, t = state.sim.copy(), state.t.copy()
        done, success, coverage = state.done.copy(), state.success.copy(), state.coverage.copy()
        for i in np.flatnonzero(~state.done):
            self._load(sim[i])
            target = ARENA_CENTRE + ARENA_CENTRE * np.clip(np.nan_to_num(acts[i]), -1.0, 1.0)
            _, _, _, _, info = self.env.step(target)
            sim[i] = self._save()
            t[i] += 1
            coverage[i] = float(info["coverage"])
            success[i] = coverage[i] > self.success_coverage
            done[i] = success[i] or (not ignore_horizon and t[i] >= self.horizon)
        return PushTState(t=t, done=done, success=success, config=state.config.copy(), sim=sim,
                          coverage=coverage)

    def observation_shape(self, kind: str) -> tuple[int, ...]:
        if kind == "state":
            return (6,)
        if kind == "image":
            return (3, IMAGE_SIZE, IMAGE_SIZE)
        raise ValueError(f"unknown observation kind {kind!r}; use one of {self.observation_kinds}")

    def _state_obs(self, sim: np.ndarray) -> np.ndarray:
        return np.array([(sim[0] - ARENA_CENTRE) / ARENA_CENTRE, (sim[1] - ARENA_CENTRE) / ARENA_CENTRE,
                         (sim[4] - ARENA_CENTRE) / ARENA_CENTRE, (sim[5] - ARENA_CENTRE) / ARENA_CENTRE,
                         np.sin(sim[6]), np.cos(sim[6])], np.float32)

    def observe(self, state: PushTState, kind: str) -> np.ndarray:
        if kind == "state":
            return np.stack([self._state_obs(s) for s in state.sim])
        if kind != "image":
            raise ValueError(f"unknown observation kind {kind!r}")
        out = []
        for s in state.sim:
            self._load(s)
            out.append(self.env._render(visualize=False).transpose(2, 0, 1))
        return np.stack(out).astype(np.uint8)

    def restore(self, anchors: np.ndarray) -> PushTState:
        t, config, sim = self._anchor_parts(anchors)
        if (np.abs(sim[:, [0, 1, 4, 5]] - ARENA_CENTRE) > ARENA_CENTRE).any():
            raise InvalidConfiguration("an anchor's pusher and block must be inside the 512 px arena")
        coverage = np.zeros(len(t))
        for i in range(len(t)):
            self._load(sim[i])
            coverage[i] = self._coverage()
        if (coverage > self.success_coverage).any():
            raise InvalidConfiguration("an anchor's task is already solved")
        return PushTState(t=t, done=np.zeros(len(t), bool), success=np.zeros(len(t), bool),
                          config=config, sim=sim, coverage=coverage)

    # descriptor, text, expert, frames -----------------------------------------------------
    def _block_centre(self, sim: np.ndarray) -> np.ndarray:
        return to_world(sim[4:7], CENTRE_OF_GRAVITY[None])[0]

    def descriptor(self, anchor: np.ndarray, t_star: int, episode_length: int) -> np.ndarray:
        sim = np.asarray(anchor, float)[1 + self.config_length:]
        distance = float(np.linalg.norm(sim[:2] - self._block_centre(sim)))
        return np.array([sim[4] / 512.0, sim[5] / 512.0, np.sin(sim[6]), np.cos(sim[6]),
                         t_star / max(1, episode_length), distance / 512.0])

    def describe_state(self, anchor: np.ndarray) -> str:
        a = np.asarray(anchor, float)
        sim = a[1 + self.config_length:]
        self._load(sim)
        return (f"block=({sim[4]:.1f},{sim[5]:.1f}) angle={sim[6]:.2f} rad "
                f"pusher=({sim[0]:.1f},{sim[1]:.1f}) coverage={self._coverage():.2f} t={int(a[0])}")

    def _expert(self, sim: np.ndarray) -> np.ndarray:
        target = self.planner.act(sim)
        return np.clip((target - ARENA_CENTRE) / ARENA_CENTRE, -1.0, 1.0)

    def expert_actions(self, state: PushTState) -> np.ndarray:
        """The planner's action for each live episode (a finished one gets zeros: its
        action is never taken, and planning costs milliseconds)."""
        return np.stack([np.zeros(2) if done else self._expert(s)
                         for s, done in zip(state.sim, state.done)])

    def expert_actions_at(self, anchors: np.ndarray) -> np.ndarray:
        return np.stack([self._expert(a[1 + self.config_length:]) for a in self._anchor_rows(anchors)])

    def render_frames(self, anchors: np.ndarray, size: int = FRAME_SIZE) -> np.ndarray:
        frames = []
        for a in self._anchor_rows(anchors):
            self._load(a[1 + self.config_length:])
            frame = self.env._render(visualize=True)
            if frame.shape[0] != size:
                import cv2

                frame = cv2.resize(frame, (size, size))
            frames.append(frame)
        return np.stack(frames).astype(np.uint8)
