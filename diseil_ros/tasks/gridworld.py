"""GridWorld 5x5 with 3 obstacles (Appendix B).

Configuration xi = (start_row, start_col, goal_row, goal_col, 3 x (obstacle_row, obstacle_col)),
valid when the store's checks pass (distinct in-grid cells, start-goal Manhattan
separation >= 3, a BFS path). Actions: 0 up, 1 down, 2 left, 3 right; a move into a wall or
an obstacle leaves the agent in place. An episode succeeds when the agent enters the goal
and fails when ``horizon`` moves pass first.

Observations are agent-centred (an egocentric top-down view, 9 x 9 cells, which always
covers the whole 5 x 5 grid): ``state`` is two flattened planes, blocked (wall or
obstacle) and goal (162 floats); ``image`` is its RGB rendering, ``cell_pixels`` pixels
per cell (3 x 27 x 27 by default): black floor, grey walls and obstacles, green goal,
red agent in the centre (as MiniGrid draws it; a white floor made every policy tried
learn several times slower). A global (allocentric) grid view was tried first and needed
about 4x more demonstrations for the same success (see README, GridWorld).
Privileged state / anchor: (agent_row, agent_col, t, *xi), 13 floats.
Descriptor phi (Table tab:descriptor): agent cell (2), signed offset to goal (2),
progress t*/T_i, Manhattan distance to goal.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from diseil_ros.constraints import ConstraintStore
from diseil_ros.constraints.checks import bfs_distances, bfs_path
from diseil_ros.tasks.base import InvalidConfiguration, Task, TaskState
from diseil_ros.tasks.gridworld_causes import gridworld_cause
from diseil_ros.tasks.symmetry import dihedral_copies

MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]], dtype=np.int64)
HELDOUT_SEED = 20_260_001
HELDOUT_SIZE = 200


@dataclass
class GridState(TaskState):
    agent: np.ndarray  # (B, 2) int
    start: np.ndarray  # (B, 2) int, the configuration's start cell
    goal: np.ndarray  # (B, 2) int
    obstacles: np.ndarray  # (B, n_obstacles, 2) int


class GridWorld(Task[GridState]):
    name = "gridworld"
    n_actions = 4
    state_observation_bound = 1.0  # occupancy planes

    def __init__(self, store: ConstraintStore, cell_pixels: int = 3) -> None:
        super().__init__(store)
        ws = self.store.node("ws_layout").properties
        self.rows, self.cols = int(ws["rows"]), int(ws["cols"])
        self.n_obstacles = int(ws["n_obstacles"])
        self.min_separation = int(ws["min_start_goal_manhattan"])
        self.horizon = int(self.store.node("succ").properties["horizon"])
        self.cell_pixels = cell_pixels
        self._heldout: np.ndarray | None = None

    # configurations -----------------------------------------------------------------
    def sample_configs(self, rng: np.random.Generator, n: int,
                       exclude: set[tuple[float, ...]] | None = None) -> np.ndarray:
        """n valid layouts drawn uniformly by rejection; ``exclude`` keeps a set disjoint."""
        exclude = exclude or set()
        out: list[np.ndarray] = []
        n_cells = self.rows * self.cols
        while len(out) < n:
            flat = rng.choice(n_cells, size=2 + self.n_obstacles, replace=False)
            cells = np.stack([flat // self.cols, flat % self.cols], axis=1)
            config = cells.reshape(-1).astype(float)
            if self.layout_key(config) in exclude or self.checker.check(config) is not None:
                continue
            out.append(config)
        return np.stack(out)

    def layout_key(self, config: np.ndarray) -> tuple[float, ...]:
        """Start, goal, and the obstacles as a set (sorted): the same layout whatever order
        its obstacles are listed in."""
        c = np.asarray(config, float)
        obstacles = sorted(map(tuple, c[4:].reshape(-1, 2).tolist()))
        return (*c[:4].tolist(), *(v for cell in obstacles for v in cell))

    def heldout_configs(self) -> np.ndarray:
        """The fixed held-out starts, shared by every run and never used for collection."""
        if self._heldout is None:
            self._heldout = self.sample_configs(np.random.default_rng(HELDOUT_SEED), HELDOUT_SIZE)
        return self._heldout

    # dynamics -------------------------------------------------------------------------
    def reset(self, configs: np.ndarray) -> GridState:
        arr = self.validate(configs).astype(np.int64)
        b = len(arr)
        return GridState(
            t=np.zeros(b, np.int64), done=np.zeros(b, bool), success=np.zeros(b, bool),
            agent=arr[:, 0:2].copy(), start=arr[:, 0:2].copy(), goal=arr[:, 2:4].copy(),
            obstacles=arr[:, 4:].reshape(b, self.n_obstacles, 2).copy(),
        )

    def step(self, state: GridState, actions: np.ndarray, ignore_horizon: bool = False) -> GridState:
        """Advance every unfinished episode by one move; finished ones stay as they are."""
        acts = np.asarray(actions, dtype=np.int64).reshape(-1)
        if acts.shape != (state.batch,) or acts.min(initial=0) < 0 or acts.max(initial=0) >= 4:
            raise ValueError(f"expected {state.batch} actions in [0, 4), got {actions!r}")
        live = ~state.done
        target = state.agent + MOVES[acts]
        inside = ((target >= 0) & (target < [self.rows, self.cols])).all(axis=1)
        on_obstacle = (target[:, None, :] == state.obstacles).all(axis=2).any(axis=1)
        move = live & inside & ~on_obstacle
        agent = np.where(move[:, None], target, state.agent)
        t = state.t + live
        success = state.success | (live & (agent == state.goal).all(axis=1))
        done = state.done | success
        if not ignore_horizon:
            done = done | (t >= self.horizon)
        return GridState(t=t, done=done, success=success, agent=agent, start=state.start,
                         goal=state.goal, obstacles=state.obstacles)

    # observations ---------------------------------------------------------------------
    @property
    def view_size(self) -> int:
        """Side of the agent-centred view: it always covers the whole grid."""
        return 2 * max(self.rows, self.cols) - 1

    def observation_shape(self, kind: str) -> tuple[int, ...]:
        v = self.view_size
        if kind == "state":
            return (2 * v * v,)
        if kind == "image":
            return (3, v * self.cell_pixels, v * self.cell_pixels)
        raise ValueError(f"unknown observation kind {kind!r}; use one of {self.observation_kinds}")

    def _planes(self, state: GridState) -> np.ndarray:
        """(B, 2, V, V) agent-centred planes: blocked (wall or obstacle) and goal."""
        b, v = state.batch, self.view_size
        half = v // 2
        planes = np.zeros((b, 2, v, v), np.float32)
        rows = np.arange(v)[None, :] - half + state.agent[:, 0:1]  # (B, V) grid row of view row
        cols = np.arange(v)[None, :] - half + state.agent[:, 1:2]
        outside = ((rows < 0) | (rows >= self.rows))[:, :, None] | \
                  ((cols < 0) | (cols >= self.cols))[:, None, :]
        planes[:, 0] = outside
        idx = np.arange(b)
        for j in range(self.n_obstacles):
            rel = state.obstacles[:, j] - state.agent + half
            planes[idx, 0, rel[:, 0], rel[:, 1]] = 1.0
        rel = state.goal - state.agent + half
        planes[idx, 1, rel[:, 0], rel[:, 1]] = 1.0
        return planes

    def observe(self, state: GridState, kind: str) -> np.ndarray:
        planes = self._planes(state)
        if kind == "state":
            return planes.reshape(state.batch, -1)
        if kind == "image":
            blocked, goal = planes[:, 0], planes[:, 1]
            centre = np.zeros_like(goal)
            centre[:, self.view_size // 2, self.view_size // 2] = 1.0
            grey = 0.5 * blocked
            rgb = np.stack([grey + centre, grey + goal, grey], axis=1)
            rgb = rgb.repeat(self.cell_pixels, axis=2).repeat(self.cell_pixels, axis=3)
            return (rgb * 255).astype(np.uint8)
        raise ValueError(f"unknown observation kind {kind!r}; use one of {self.observation_kinds}")

    def symmetric_copies(self, observations: np.ndarray, actions: np.ndarray, kind: str
                         ) -> tuple[np.ndarray, np.ndarray]:
        """The eight rotations and reflections of the agent-centred views (the view is
        square and centred on the agent, so each is the view of the turned or mirrored
        layout), with the moves relabelled: (8N, ...), (8N,)."""
        obs = np.asarray(observations)
        n, v = len(obs), self.view_size
        views = obs.reshape(n, 2, v, v) if kind == "state" else obs
        copies, labels = dihedral_copies(views, actions, MOVES)
        return copies.reshape(len(copies), *obs.shape[1:]), labels

    # anchors, descriptor, expert -------------------------------------------------------
    @property
    def anchor_width(self) -> int:
        return 3 + self.config_length

    def anchor(self, state: GridState) -> np.ndarray:
        """(agent_row, agent_col, t, *xi): enough to restore the episode exactly."""
        return np.concatenate([state.agent, state.t[:, None], self.configs_of(state)],
                              axis=1).astype(float)

    def configs_of(self, state: GridState) -> np.ndarray:
        return np.concatenate([state.start, state.goal, state.obstacles.reshape(state.batch, -1)],
                              axis=1).astype(float)

    def config_at(self, anchor: np.ndarray) -> np.ndarray | None:
        """The layout with the agent started on the cell it stood on at t*."""
        state = self.restore(np.asarray(anchor, float)[None, :])
        return np.concatenate([state.agent[0], state.goal[0],
                               state.obstacles[0].ravel()]).astype(float)

    def restore(self, anchors: np.ndarray) -> GridState:
        arr = np.asarray(anchors, dtype=float)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != 3 + self.config_length:
            raise InvalidConfiguration(
                f"a gridworld anchor has {3 + self.config_length} values "
                f"(agent_row, agent_col, t, configuration), got shape {np.shape(anchors)}")
        ints = arr.astype(np.int64)
        if not np.array_equal(ints, arr):
            raise InvalidConfiguration("a gridworld anchor holds whole cells and steps")
        self.validate(arr[:, 3:])
        agent, t, layout = ints[:, 0:2], ints[:, 2], ints[:, 3:]
        b = len(arr)
        obstacles = layout[:, 4:].reshape(b, self.n_obstacles, 2)
        inside = ((agent >= 0) & (agent < [self.rows, self.cols])).all(axis=1)
        blocked = (agent[:, None, :] == obstacles).all(axis=2).any(axis=1)
        if not inside.all() or blocked.any():
            raise InvalidConfiguration("an anchor's agent must stand on a free in-grid cell")
        if (t < 0).any() or (t >= self.horizon).any():
            raise InvalidConfiguration(f"an anchor's step must be in [0, {self.horizon})")
        at_goal = (agent == layout[:, 2:4]).all(axis=1)
        if at_goal.any():
            raise InvalidConfiguration("an anchor's agent is already on the goal")
        return GridState(t=t.copy(), done=np.zeros(b, bool), success=np.zeros(b, bool),
                         agent=agent.copy(), start=layout[:, 0:2].copy(),
                         goal=layout[:, 2:4].copy(), obstacles=obstacles.copy())

    def descriptor(self, anchor: np.ndarray, t_star: int, episode_length: int) -> np.ndarray:
        a = np.asarray(anchor, dtype=float)
        row, col = a[0], a[1]
        goal_row, goal_col = a[5], a[6]
        d_row, d_col = goal_row - row, goal_col - col
        progress = t_star / max(1, episode_length)
        return np.array([row, col, d_row, d_col, progress, abs(d_row) + abs(d_col)], dtype=float)

    def failure_cause(self, states: np.ndarray, actions: np.ndarray,
                      final_state: np.ndarray) -> tuple[str, str] | None:
        """The terminal cycle and the first off-path step (``tasks.gridworld_causes``)."""
        cause = gridworld_cause(states, actions, final_state, self.rows, self.cols)
        return cause.root_cause, cause.phase

    def bridge_starts(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """New starts between two failures: every cell of the rectangle spanned by their
        agent cells at t*, as the start of either failure's layout (its goal and
        obstacles), where the store admits it (distinct cells, separation, a path)."""
        a, b = (np.asarray(x, float).astype(np.int64) for x in (first, second))
        (r0, r1), (c0, c1) = sorted((a[0], b[0])), sorted((a[1], b[1]))
        out = []
        for layout in (a[3:], b[3:]):
            for row in range(r0, r1 + 1):
                for col in range(c0, c1 + 1):
                    config = np.concatenate([[row, col], layout[2:]]).astype(float)
                    if self.checker.check(config) is None:
                        out.append(config)
        return np.array(out).reshape(-1, self.config_length)

    def start_descriptor(self, config: np.ndarray) -> np.ndarray:
        c = np.asarray(config, float)
        return self.descriptor(np.concatenate([c[:2], [0.0], c]), 0, self.horizon)

    def render_frames(self, anchors: np.ndarray, pixels: int = 16) -> np.ndarray:
        """A top-down picture of the whole grid, ``pixels`` per cell: black floor, grey
        obstacles, green goal, blue start cell, red agent, a dark grid line between cells."""
        arr = np.atleast_2d(np.asarray(anchors, float)).astype(np.int64)
        frames = np.zeros((len(arr), self.rows, self.cols, 3), np.uint8)
        for i, a in enumerate(arr):
            agent, start, goal = a[0:2], a[3:5], a[5:7]
            frames[i, start[0], start[1]] = (40, 60, 200)
            for j in range(self.n_obstacles):
                frames[i, a[7 + 2 * j], a[8 + 2 * j]] = (128, 128, 128)
            frames[i, goal[0], goal[1]] = (0, 200, 0)
            frames[i, agent[0], agent[1]] = (220, 30, 30)
        big = frames.repeat(pixels, axis=1).repeat(pixels, axis=2)
        big[:, ::pixels, :, :] = (60, 60, 60)
        big[:, :, ::pixels, :] = (60, 60, 60)
        return big

    def describe_state(self, anchor: np.ndarray) -> str:
        a = np.asarray(anchor, float).astype(np.int64)
        cells = ";".join(f"({a[7 + 2 * j]},{a[8 + 2 * j]})" for j in range(self.n_obstacles))
        return (f"agent=({a[0]},{a[1]}) start=({a[3]},{a[4]}) goal=({a[5]},{a[6]}) "
                f"obstacles={cells} t={a[2]}")

    def optimal_actions(self, anchors: np.ndarray) -> np.ndarray:
        """Every move onto a shortest path: the expert's BFS takes one of them by its fixed
        expansion order, and the symmetric copies teach the others as often."""
        arr = np.asarray(anchors, dtype=np.int64).reshape(-1, 3 + self.config_length)
        optimal = np.zeros((len(arr), len(MOVES)), bool)
        for i, row in enumerate(arr):
            obstacles = row[7:].reshape(self.n_obstacles, 2)
            blocked = {(int(r), int(c)) for r, c in obstacles}
            distance = bfs_distances(self.rows, self.cols, blocked, (int(row[5]), int(row[6])))
            here = distance.get((int(row[0]), int(row[1])))
            if here is None or here == 0:
                continue
            for a, (dr, dc) in enumerate(MOVES):
                optimal[i, a] = distance.get((int(row[0] + dr), int(row[1] + dc))) == here - 1
        return optimal

    def expert_actions(self, state: GridState) -> np.ndarray:
        """The first move of a BFS shortest path (up, down, left, right expansion order)."""
        actions = np.zeros(state.batch, np.int64)
        for i in range(state.batch):
            blocked = {(int(cell[0]), int(cell[1])) for cell in state.obstacles[i]}
            start = (int(state.agent[i, 0]), int(state.agent[i, 1]))
            goal = (int(state.goal[i, 0]), int(state.goal[i, 1]))
            path = bfs_path(self.rows, self.cols, blocked, start, goal)
            if path is None or len(path) < 2:
                continue
            move = np.array(path[1]) - np.array(path[0])
            actions[i] = int(np.flatnonzero((MOVES == move).all(axis=1))[0])
        return actions
