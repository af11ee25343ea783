"""The interface every task implements, batched over episodes.

A task steps many episodes at once (arrays with a leading batch axis B); a single
episode is a batch of one. Shapes:
- configuration: (B, L) floats, L = ``config_length`` (the store's config_fields);
- observation: ``state`` (B, Do) float32, ``image`` (B, 3, H, W) uint8;
- action: (B,) int for discrete tasks;
- anchor: (B, P) floats, the privileged state a SELECT prescription restores.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Generic, TypeVar

import numpy as np

from diseil_ros.constraints import ConstraintStore, SymbolicChecker
from diseil_ros.core.types import Start

# An expert may run past the horizon (a SELECT hands it an episode at t*); it stops at
# this many times the horizon, so a broken expert cannot loop forever.
EXPERT_HORIZON_FACTOR = 4
VALIDATION_SEED = 20_261_218

Controller = Callable[[Any, np.ndarray], np.ndarray]
"""(batch state, indices of the live episodes) -> the live episodes' actions."""


class InvalidConfiguration(ValueError):
    """A reset or restore was asked for a configuration the task cannot take."""


@dataclass
class TaskState:
    """Opaque per-task batch state; tasks subclass it."""

    t: np.ndarray  # (B,) steps taken
    done: np.ndarray  # (B,) bool
    success: np.ndarray  # (B,) bool

    @property
    def batch(self) -> int:
        return len(self.t)


@dataclass
class SimulatedState(TaskState):
    """The state of a task with a physics simulator: each episode's configuration and its
    flattened simulator state."""

    config: np.ndarray  # (B, L)
    sim: np.ndarray  # (B, S)


class SimulatorAnchors:
    """Anchors of a simulated task: (t, configuration, simulator state) per episode, so a
    restore needs nothing but the anchor. ``sim_width`` is S."""

    name: str
    config_length: int
    horizon: int

    if TYPE_CHECKING:  # Task's, after this class in the task's bases
        def validate(self, configs: np.ndarray) -> np.ndarray: ...

    @property
    def sim_width(self) -> int:
        raise NotImplementedError

    def anchor(self, state: SimulatedState) -> np.ndarray:
        return np.concatenate([state.t[:, None].astype(float), state.config, state.sim], axis=1)

    def configs_of(self, state: SimulatedState) -> np.ndarray:
        return state.config.copy()

    def _anchor_rows(self, anchors: np.ndarray) -> np.ndarray:
        """(B, 1 + L + S) anchors as finite floats, or InvalidConfiguration naming the width."""
        arr = np.atleast_2d(np.asarray(anchors, float))
        width = 1 + self.config_length + self.sim_width
        if arr.ndim != 2 or arr.shape[1] != width:
            raise InvalidConfiguration(f"a {self.name} anchor has {width} values (t, configuration, "
                                       f"simulator state), got shape {np.shape(anchors)}")
        if not np.all(np.isfinite(arr)):
            raise InvalidConfiguration(f"a {self.name} anchor must be finite")
        return arr

    def _anchor_parts(self, anchors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t (B,), configurations (B, L), simulator states (B, S)) of anchors to restore,
        each checked: a valid configuration, a whole step inside the horizon."""
        arr = self._anchor_rows(anchors)
        config = self.validate(arr[:, 1:1 + self.config_length])
        t = arr[:, 0].astype(np.int64)
        if (t < 0).any() or (t >= self.horizon).any() or (arr[:, 0] != t).any():
            raise InvalidConfiguration(f"an anchor's step must be in [0, {self.horizon}), a whole "
                                       "number")
        return t, config, arr[:, 1 + self.config_length:].copy()


@dataclass
class ExpertTrajectory:
    """The expert's part of a demonstration: what the learner is trained on."""

    observations: np.ndarray  # (T, *obs_shape)
    actions: np.ndarray  # (T,)
    success: bool
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    """(T, P) the privileged state at each step (what the coverage record describes);
    (0, 0) where a source did not keep them."""
    taught_by: str = "scripted"  # the scripted oracle, or the teacher who answered
    teacher_seconds: float | None = None  # a teacher's; None: the expert's measured seconds
    decision_seconds: float = 0.0  # a teacher's: from the request shown to the answer

    @property
    def expert_steps(self) -> int:
        return len(self.actions)


StateT = TypeVar("StateT", bound=TaskState)


class Task(ABC, Generic[StateT]):
    name: str
    horizon: int
    n_actions: int  # discrete tasks; continuous ones give action_dim (a property there)
    action_kind: str = "discrete"
    observation_kinds: tuple[str, ...] = ("state", "image")

    # Configurations validate() remembers as accepted, at most; then it starts over.
    ACCEPTED_MEMO_SIZE = 65536

    def __init__(self, store: ConstraintStore) -> None:
        self.store = store
        self.checker = SymbolicChecker(store)
        self._accepted: set[bytes] = set()
        self._heldout: np.ndarray | None = None

    @property
    def action_width(self) -> int:
        """Values per action in a message row: 1 for a discrete action, else action_dim."""
        return 1 if self.action_kind == "discrete" else self.action_dim

    if TYPE_CHECKING:
        @property
        def action_dim(self) -> int: ...

    teleop_kind: str = "keys"
    """How a person at the station drives a continuous-action task: ``keys`` (held keys
    make end-effector deltas) or ``pointer`` (the mouse on the picture is the target)."""

    action_origin: tuple[int, ...] | None = None
    """The entries of the state observation that an action is a position relative to, in
    the action's own units (Push-T: the pusher's position, since its action is the
    pusher's target); None where the action is not a position (the robots' deltas)."""

    state_observation_bound: float = 1e6
    """No component of a state observation of this task exceeds this magnitude: a
    demonstration that holds one did not come from it (and would swamp the fit)."""

    @property
    def expert_step_limit(self) -> int:
        """The most steps one expert demonstration may take."""
        return self.horizon * EXPERT_HORIZON_FACTOR

    def begin(self, starts: Start | list[Start]) -> StateT:
        """A batch state at the given starts: every one a configuration reset, or every one
        an anchored state restored (a batch is never mixed)."""
        batch = [starts] if isinstance(starts, Start) else list(starts)
        if not batch:
            raise ValueError("a batch needs at least one start")
        anchored = {s.from_anchor for s in batch}
        if len(anchored) != 1:
            raise ValueError("a batch restores anchors or resets configurations, not both")
        if anchored.pop():
            return self.restore(np.stack([np.asarray(s.anchor_state, float) for s in batch]))
        return self.reset(np.stack([np.asarray(s.config, float) for s in batch]))

    @property
    def config_length(self) -> int:
        return len(self.store.metadata.config_fields)

    @property
    def anchor_width(self) -> int | None:
        """Values in one anchor row, where the task knows it without its simulator (None:
        a simulator's state, whose size the simulator tells; ``restore`` checks it)."""
        return None

    def validate(self, configs: np.ndarray) -> np.ndarray:
        """Return configs as a (B, L) array or raise InvalidConfiguration with the reason."""
        arr = np.asarray(configs, dtype=float)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != self.config_length:
            raise InvalidConfiguration(
                f"{self.name} configurations have {self.config_length} values "
                f"({', '.join(self.store.metadata.config_fields)}), got shape {np.shape(configs)}")
        for i, config in enumerate(arr):
            key = config.tobytes()
            if key in self._accepted:  # the checks depend on the store alone
                continue
            verdict = self.checker.check(config)
            if verdict is not None:
                raise InvalidConfiguration(f"configuration {i} rejected ({verdict[0]}): {verdict[1]}")
            if len(self._accepted) >= self.ACCEPTED_MEMO_SIZE:
                self._accepted.clear()
            self._accepted.add(key)
        return arr

    @abstractmethod
    def sample_configs(self, rng: np.random.Generator, n: int,
                       exclude: set[tuple[float, ...]] | None = None) -> np.ndarray: ...

    heldout_seed = 20_260_101
    heldout_size = 100

    def heldout_configs(self) -> np.ndarray:
        """The fixed held-out starts: ``heldout_size`` drawn with ``heldout_seed``."""
        if self._heldout is None:
            self._heldout = self.sample_configs(np.random.default_rng(self.heldout_seed), self.heldout_size)
        return self._heldout.copy()

    def workspace(self) -> dict[str, tuple[float, float]]:
        """Each configuration field's range, from whichever of the store's Workspace nodes
        bounds it (a box-configured task)."""
        bounds = {k: v for node in self.store.nodes_of("Workspace") for k, v in node.properties.items()}
        return {f: (float(bounds[f][0]), float(bounds[f][1])) for f in self.store.metadata.config_fields}

    def layout_key(self, config: np.ndarray) -> tuple[float, ...]:
        """What makes two configurations the same start (exclusion compares these)."""
        return tuple(float(v) for v in np.asarray(config, float))

    def validation_configs(self) -> np.ndarray:
        """A fixed validation set, as large as the held-out one and disjoint from it: every
        design choice (|D0|, the policy's settings) is made on it, and the held-out set
        only ever measures the reported numbers. Collection excludes both."""
        if getattr(self, "_validation", None) is None:
            heldout = self.heldout_configs()
            self._validation = self.sample_configs(
                np.random.default_rng(VALIDATION_SEED), len(heldout),
                exclude={self.layout_key(c) for c in heldout})
        return self._validation

    def reserved_layouts(self) -> set[tuple[float, ...]]:
        """The held-out and validation starts, which collection never draws."""
        return {self.layout_key(c) for c in (*self.heldout_configs(), *self.validation_configs())}

    def symmetric_copies(self, observations: np.ndarray, actions: np.ndarray, kind: str
                         ) -> tuple[np.ndarray, np.ndarray]:
        """Demonstration samples and their copies under the task's symmetries (the
        originals first), for data augmentation; a task without symmetries has none."""
        raise NotImplementedError(f"{self.name} has no symmetries to augment with")

    @abstractmethod
    def observation_shape(self, kind: str) -> tuple[int, ...]:
        """The shape of one observation of ``kind`` (state or image)."""

    @abstractmethod
    def reset(self, configs: np.ndarray) -> StateT: ...

    @abstractmethod
    def step(self, state: StateT, actions: np.ndarray,
             ignore_horizon: bool = False) -> StateT: ...

    @abstractmethod
    def observe(self, state: StateT, kind: str) -> np.ndarray: ...

    @abstractmethod
    def anchor(self, state: StateT) -> np.ndarray: ...

    @abstractmethod
    def restore(self, anchors: np.ndarray) -> StateT: ...

    @abstractmethod
    def configs_of(self, state: StateT) -> np.ndarray:
        """(B, L): the configuration each episode of ``state`` was reset to."""

    def config_at(self, anchor: np.ndarray) -> np.ndarray | None:
        """(L,) a configuration whose reset stands where the anchored state (P,) stands, for a
        teacher who edits an anchored start as a configuration; None where a reset cannot
        reach it (a robot arm's pose is not part of a configuration)."""
        return None

    @abstractmethod
    def descriptor(self, anchor: np.ndarray, t_star: int, episode_length: int) -> np.ndarray: ...

    def demonstrated_descriptors(self, states: np.ndarray) -> np.ndarray:
        """phi of every state a demonstration visited, (T, d), its progress the step's share
        of the demonstration (as a failure's is t*/T_i): the rows a demonstration adds to
        the coverage record."""
        n = len(states)
        return np.stack([self.descriptor(s, i, n) for i, s in enumerate(states)])

    def bridge_starts(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """Candidate new start configurations (n, L) built from two failures' anchored
        states, for the deterministic BRIDGE rule; a task without a construction offers
        none, and the rule then only selects."""
        return np.zeros((0, self.config_length))

    def start_descriptor(self, config: np.ndarray) -> np.ndarray:
        """phi of a configuration's start state (t* = 0)."""
        return self.descriptor(self.anchor(self.reset(np.asarray(config, float)[None]))[0], 0,
                               self.horizon)

    @abstractmethod
    def expert_actions(self, state: StateT) -> np.ndarray: ...

    @abstractmethod
    def render_frames(self, anchors: np.ndarray) -> np.ndarray:
        """(B, H, W, 3) uint8 pictures of privileged states, for the vision-language model."""

    @abstractmethod
    def describe_state(self, anchor: np.ndarray) -> str:
        """One line of text naming what a privileged state holds (the prompts' evidence)."""

    def failure_cause(self, states: np.ndarray, actions: np.ndarray,
                      final_state: np.ndarray) -> tuple[str, str] | None:
        """Ground truth for a failed episode: (root cause, phase) in the store's vocabulary,
        from its privileged states (T, P) before each step, its T actions and its final
        state; None where the task has no such oracle (the reasoning stack's labels are
        then the only ones)."""
        return None

    def optimal_actions(self, anchors: np.ndarray) -> np.ndarray | None:
        """(B, n_actions) bool: the actions at privileged states (B, P) that are as good as
        the expert's (a discrete task whose expert breaks ties among equally good moves);
        None where the task cannot say, and an action then matches only the expert's own."""
        return None

    def expert_actions_at(self, anchors: np.ndarray) -> np.ndarray:
        """The expert's actions at privileged states (B, P), read as they are: a
        demonstration may run past the horizon, where ``restore`` would refuse them."""
        return self.expert_actions(self.restore(anchors))

    def expert_labels(self, states: StateT, kind: str) -> ExpertTrajectory:
        """The expert's action at each of a batch of single states (no rollout)."""
        return ExpertTrajectory(self.observe(states, kind), self.expert_actions(states), True,
                                self.anchor(states))

    def expert_demonstration(self, state: StateT, kind: str,
                             max_steps: int | None = None) -> ExpertTrajectory:
        """Let the expert control a batch-of-one state until the episode ends (or for
        ``max_steps`` steps)."""
        if state.batch != 1:
            raise ValueError("an expert demonstration runs one episode")
        observations: list[np.ndarray] = []
        actions: list[np.ndarray] = []
        states: list[np.ndarray] = []

        def expert(state: StateT, live: np.ndarray) -> np.ndarray:
            observations.append(self.observe(state, kind)[0])
            states.append(self.anchor(state)[0])
            action = self.expert_actions(state)
            actions.append(action[0])
            return action

        state = drive(self, state, expert, expert=True, max_steps=max_steps)
        if not actions:
            raise ValueError("the expert was handed a finished episode")
        dtype = np.int64 if self.action_kind == "discrete" else np.float64
        return ExpertTrajectory(np.stack(observations), np.asarray(actions, dtype=dtype),
                                bool(state.success[0]), np.stack(states))


def batch_actions(task: Task[Any], batch: int, live: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The live episodes' actions in a full batch (finished episodes get zeros)."""
    acts = np.asarray(actions)
    if task.action_kind == "discrete":
        full = np.zeros(batch, np.int64)
    else:
        full = np.zeros((batch, task.action_dim), float)
    full[live] = acts
    return full


def drive(task: Task[Any], state: StateT, controller: Controller, *, expert: bool = False,
          max_steps: int | None = None) -> StateT:
    """The one step loop: every rollout, gate, expert and stream steps through here.

    Each step the controller is asked for the live episodes' actions (it may observe,
    record or exchange messages first), then the batch steps. An expert runs past the
    horizon, up to ``expert_step_limit`` steps; ``max_steps`` stops earlier.
    """
    limit = task.expert_step_limit if expert else None
    if max_steps is not None:
        limit = max_steps if limit is None else min(limit, max_steps)
    steps = 0
    while not state.done.all() and (limit is None or steps < limit):
        live = np.flatnonzero(~state.done)
        actions = controller(state, live)
        state = task.step(state, batch_actions(task, state.batch, live, actions),
                          ignore_horizon=expert)
        steps += 1
    return state
