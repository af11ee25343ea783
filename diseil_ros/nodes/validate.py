"""What a node accepts at its service boundary, one function per message type.

Each function decodes a request's message into core types and refuses, with a
``ValueError`` that names the field, what would otherwise poison a node or crash it: array
lengths that do not match their dims, values that are not finite, actions outside the
task's action space, demonstrations longer than an expert may run, episode ids that
repeat, configurations the task cannot take, indices outside the round, unbounded waits.
"""
from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from diseil_ros.config import MAX_EPISODES, PrescribeConfig
from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.prescribe import Kind
from diseil_ros.core.types import Allocation, Failure, Start
from diseil_ros.core.prioritize import MemoryEntry
from diseil_ros.recording.decode import allocation, failure, rows, trajectory
from diseil_ros.recording.decode import memory_entries as memory_entries_of, start as start_of
from diseil_ros.tasks.base import ExpertTrajectory, Task

MAX_WAIT_S = 600.0
"""The longest a request may ask a node to wait for anything."""


def wait_seconds(value: float, field: str, default: float, limit: float = MAX_WAIT_S) -> float:
    """A requested timeout: 0 takes ``default``; otherwise finite, positive, at most
    ``limit`` (a teacher's step may wait a day: ``teacher.idle_timeout_s``)."""
    if value == 0:
        return default
    if not math.isfinite(value) or not 0 < value <= min(limit, 86_400.0):
        raise ValueError(f"{field} must be a number of seconds in (0, {min(limit, 86_400.0):.0f}], "
                         f"got {value}")
    return float(value)


def get_failures(req: Any) -> float:
    """A GetFailures request: a finite eta of at least 0 (a loss threshold), a run length
    of at least one step, at most a rollout's worth of distinct episode ids; its wait in
    seconds."""
    if not math.isfinite(req.eta) or req.eta < 0:
        raise ValueError(f"eta must be a finite loss threshold of at least 0, got {req.eta}")
    if req.run_length < 1:
        raise ValueError("run_length must be at least 1 step")
    if len(req.episode_ids) > MAX_EPISODES:
        raise ValueError(f"episode_ids holds {len(req.episode_ids)} ids; a rollout holds at "
                         f"most {MAX_EPISODES} episodes")
    if len(set(req.episode_ids)) != len(req.episode_ids):
        raise ValueError("episode_ids repeat")
    return wait_seconds(req.timeout_s, "timeout_s", 10.0)


def demonstration(msg: Any, task: Task[Any], obs_kind: str) -> ExpertTrajectory:
    """A Demonstration a policy may be trained on, or scored on."""
    if msg.length == 0:
        raise ValueError("demonstration.length is 0: a demonstration has at least one step")
    if msg.length > task.expert_step_limit:
        raise ValueError(f"demonstration.length {msg.length} exceeds the {task.expert_step_limit} "
                         f"steps an expert may take on {task.name}")
    if msg.action_dim != task.action_width:
        raise ValueError(f"demonstration.action_dim is {msg.action_dim}; {task.name} actions "
                         f"have {task.action_width}")
    if len(msg.actions) != msg.length * msg.action_dim:
        raise ValueError(f"demonstration.actions holds {len(msg.actions)} values, not length x "
                         f"action_dim = {msg.length * msg.action_dim}")
    actions = np.asarray(msg.actions, float)
    if not np.all(np.isfinite(actions)):
        raise ValueError("demonstration.actions holds values that are not finite")
    if not np.all(np.isfinite(np.asarray(msg.privileged, float))):
        raise ValueError("demonstration.privileged holds values that are not finite")
    if task.action_kind == "discrete" and (
            np.any(actions != np.round(actions)) or actions.min() < 0
            or actions.max() >= task.n_actions):
        raise ValueError(f"demonstration.actions must be whole numbers in [0, {task.n_actions})")
    traj = trajectory(msg)
    shape = (int(msg.length), *task.observation_shape(obs_kind))
    if traj.observations.shape != shape:
        raise ValueError(f"demonstration observations have shape {traj.observations.shape}; "
                         f"{task.name} {obs_kind} observations of {msg.length} steps are {shape}")
    if traj.observations.dtype.kind == "f":
        if not np.all(np.isfinite(traj.observations)):
            raise ValueError("demonstration.state holds values that are not finite")
        bound = task.state_observation_bound
        if np.any(np.abs(traj.observations) > bound):
            raise ValueError(f"demonstration.state holds values beyond +-{bound:g}, outside "
                             f"{task.name}'s observations")
    return traj


MAX_DESCRIPTOR_VALUES = 256
"""The longest descriptor phi a failure may carry (the tasks' have 6 to 16)."""


def failure_records(msgs: Sequence[Any], task: Task[Any] | None = None) -> list[Failure]:
    """A round's FailureRecords: decoded, finite, unique, and (given the task) from starts
    the task takes."""
    failures = [failure(m) for m in msgs]
    ids = [f.episode_id for f in failures]
    if len(set(ids)) != len(ids):
        raise ValueError(f"failures name episode ids more than once: {sorted(ids)}")
    widths = sorted({len(f.descriptor) for f in failures})
    if len(widths) > 1:
        raise ValueError(f"failures' descriptors have different lengths: {widths}")
    if widths and not 0 < widths[0] <= MAX_DESCRIPTOR_VALUES:
        raise ValueError(f"a descriptor has {widths[0]} values; a task's has 1 to "
                         f"{MAX_DESCRIPTOR_VALUES}")
    for f in failures:
        for field in ("start_config", "anchor_state", "descriptor", "loss_trace", "states"):
            if getattr(f, field) is not None and not np.all(np.isfinite(getattr(f, field))):
                raise ValueError(f"failure of episode {f.episode_id}: {field} is not finite")
        if task is not None:  # InvalidConfiguration (a ValueError) names the check
            task.validate(f.start_config)
            width = task.anchor_width
            if width is not None and f.anchor_state is not None \
                    and len(f.anchor_state) not in (0, width):
                raise ValueError(f"failure of episode {f.episode_id}: anchor_state has "
                                 f"{len(f.anchor_state)} values; {task.name}'s anchors have "
                                 f"{width}")
    return failures


MAX_COVERAGE_VALUES = 10_000_000
"""The most descriptor values a Prescribe request's coverage record may carry."""
MAX_REASON_CHARS = 4000  # a target_reason names at most RIVALS_SHOWN rivals: a few hundred


def at_most_chars(field: str, text: str, limit: int) -> None:
    if len(text) > limit:
        raise ValueError(f"{field} has {len(text)} characters, at most {limit}")


def coverage(req: Any, failures: Sequence[Failure]) -> CoverageRecord:
    """A Prescribe request's coverage record: rows as wide as the failures' descriptors,
    finite, and of a bounded size."""
    if len(req.coverage) > MAX_COVERAGE_VALUES:
        raise ValueError(f"coverage holds {len(req.coverage)} values, more than "
                         f"{MAX_COVERAGE_VALUES}")
    covered = rows(req.coverage, req.coverage_dim, ("coverage", "coverage_dim"))
    if covered.size and failures and covered.shape[1] != len(failures[0].descriptor):
        raise ValueError(f"coverage_dim is {req.coverage_dim}; the failures' descriptors "
                         f"have {len(failures[0].descriptor)} values")
    if not np.all(np.isfinite(covered)):
        raise ValueError("coverage holds values that are not finite")
    record = CoverageRecord()
    record.add(covered)
    return record


def mode_set(msg: Any, failures: Sequence[Failure]) -> Allocation:
    """A ModeSet that fits the failures it came with."""
    alloc = allocation(msg)
    n, part = len(failures), alloc.partition
    if msg.n_failures != n or msg.k != len(part.modes):
        raise ValueError(f"the mode set says {msg.n_failures} failures in {msg.k} modes but "
                         f"holds {len(part.modes)} modes of {n} failures")
    if part.standardized.shape[0] != n:
        raise ValueError(f"the mode set covers {part.standardized.shape[0]} failures but {n} "
                         "were sent")
    width = len(failures[0].descriptor) if failures else part.standardized.shape[-1]
    arrays = [("standardized", part.standardized, (n, width)), ("mean", part.mean, (width,)),
              ("scale", part.scale, (width,))]
    for mode in part.modes:
        arrays += [(f"modes[{mode.index}].centroid", mode.centroid, (width,)),
                   (f"modes[{mode.index}].standardized_centroid", mode.standardized_centroid,
                    (width,))]
    for field, values, shape in arrays:
        if np.shape(values) != shape:
            raise ValueError(f"mode_set.{field} has shape {np.shape(values)}; the failures' "
                             f"descriptors make it {shape}")
    for field in ("standardized", "mean", "scale"):
        if not np.all(np.isfinite(getattr(part, field))):
            raise ValueError(f"mode_set.{field} is not finite")
    if np.any(part.scale <= 0):
        raise ValueError("mode_set.scale must be positive")
    for mode in part.modes:
        if not mode.members or any(not 0 <= i < n for i in mode.members):
            raise ValueError(f"mode {mode.index} names members outside the {n} failures")
        if mode.representative not in mode.members:
            raise ValueError(f"mode {mode.index}: representative_index {mode.representative} "
                             "is not one of its members")
        if not (np.all(np.isfinite(mode.centroid)) and np.all(np.isfinite(mode.standardized_centroid))):
            raise ValueError(f"mode {mode.index}: centroid is not finite")
    members = sorted(i for mode in part.modes for i in mode.members)
    if members != list(range(n)):
        raise ValueError(f"the modes do not partition the {n} failures: each belongs to one mode")
    at_most_chars("mode_set.target_reason", alloc.target_reason, MAX_REASON_CHARS)
    if not alloc.context:
        raise ValueError("mode_set.context_indices is empty: the prescriber needs a context set")
    if any(not 0 <= i < n for i in alloc.context) or len(set(alloc.context)) != len(alloc.context):
        raise ValueError("mode_set.context_indices must be distinct failures of the request")
    return alloc


def memory_entries(msgs: Sequence[Any], round_index: int,
                   width: int | None = None) -> list[MemoryEntry]:
    """The cluster memory sent with a Partition request: finite entries of earlier rounds,
    all of one descriptor width (``width``, the failures' descriptors', when given)."""
    entries = memory_entries_of(msgs)
    widths = {e.centroid.shape for e in entries}
    if len(widths) > 1:
        raise ValueError(f"memory centroids have different shapes: {sorted(widths)}")
    if width is not None and widths and widths != {(width,)}:
        (shape,) = widths
        raise ValueError(f"memory centroids have {int(np.prod(shape))} values, the failures' "
                         f"descriptors {width}")
    for i, e in enumerate(entries):
        if not (np.all(np.isfinite(e.centroid)) and math.isfinite(e.mean_peak_loss)):
            raise ValueError(f"memory[{i}] is not finite")
        if e.round_index >= round_index:
            raise ValueError(f"memory[{i}] is from round {e.round_index}, not before round "
                             f"{round_index}")
    return entries


def start(msg: Any, task: Task[Any]) -> Start:
    """A Start the task can begin from, consistent with itself: a configuration the task
    takes, or an anchored state it restores whose step is ``anchor_step``."""
    begin = start_of(msg)
    if msg.from_anchor:
        anchor = np.asarray(begin.anchor_state, float)
        if not len(anchor) or not np.all(np.isfinite(anchor)):
            raise ValueError("start.anchor_state must be a finite anchored state")
        state = task.restore(anchor)  # InvalidConfiguration (a ValueError) names the check
        if int(state.t[0]) != begin.anchor_step:
            raise ValueError(f"start.anchor_step {begin.anchor_step} differs from the step "
                             f"{int(state.t[0])} the anchored state holds")
        if len(begin.config) and not np.array_equal(task.configs_of(state)[0], begin.config):
            raise ValueError("start.config differs from the configuration of start.anchor_state")
        return begin
    if len(msg.anchor_state) or msg.anchor_step:
        raise ValueError("start.anchor_state and start.anchor_step are for from_anchor starts only")
    if not np.all(np.isfinite(begin.config)):
        raise ValueError("start.config is not finite")
    task.validate(begin.config)
    return begin


# what a teacher types, and what a teacher is asked -------------------------------------
MAX_TEACHER_NAME = 64
MAX_TEACHER_REASON = 2000
MAX_J = next(m.le for m in PrescribeConfig.model_fields["j_max"].metadata if hasattr(m, "le"))
# control characters (ESC included), zero-width and bidirectional overrides: they can make
# a terminal, the page or the report show something other than what was recorded
_HIDDEN = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u200b-\u200f\u202a-\u202e\u2066-\u2069]")
_MARKUP = re.compile("[<>&\"'`]")


def teacher_name(value: str) -> str:
    """A teacher's name as recorded (``taught_by``): 1-64 visible characters, no markup.
    The one check for the station's ``--teacher`` and any client's AnswerTeacher."""
    if not value.strip() or len(value) > MAX_TEACHER_NAME:
        raise ValueError(f"a teacher's name has 1 to {MAX_TEACHER_NAME} characters, got "
                         f"{len(value)}")
    if _HIDDEN.search(value) or "\n" in value or "\t" in value:
        raise ValueError("a teacher's name holds a control, zero-width or direction character")
    if _MARKUP.search(value):
        raise ValueError("a teacher's name holds one of < > & \" ' `")
    return value


def teacher_reason(value: str) -> str:
    """A decline's reason: at most 2000 characters, lines and tabs allowed, nothing hidden."""
    if len(value) > MAX_TEACHER_REASON:
        raise ValueError(f"a reason has at most {MAX_TEACHER_REASON} characters, got {len(value)}")
    if _HIDDEN.search(value):
        raise ValueError("a reason holds a control, zero-width or direction character")
    return value


def consult_request(req: Any, task: Task[Any]) -> None:
    """A ConsultTeacher request the teacher can be shown: 1 <= attempt <= j_max <= 100, a
    finite severity, a mode size, and cited failures that pass ``failure_records``."""
    if not 1 <= req.j_max <= MAX_J:
        raise ValueError(f"j_max must be in [1, {MAX_J}], got {req.j_max}")
    if not 1 <= req.attempt <= req.j_max:
        raise ValueError(f"attempt must be in [1, j_max = {req.j_max}], got {req.attempt}")
    if not math.isfinite(req.target_severity):
        raise ValueError(f"target_severity must be finite, got {req.target_severity}")
    if req.target_mode_size < 1:
        raise ValueError("target_mode_size must be at least 1")
    if req.prescription.kind not in (Kind.SELECT, Kind.BRIDGE, Kind.FALLBACK):
        raise ValueError(f"prescription.kind must be SELECT, BRIDGE or FALLBACK (a proposal "
                         f"the teacher judges), got {req.prescription.kind[:40]!r}")
    at_most_chars("edit_refused", req.edit_refused, MAX_REASON_CHARS)
    if len(req.context_episode_ids) > MAX_EPISODES:
        raise ValueError(f"context_episode_ids holds {len(req.context_episode_ids)} ids, more "
                         f"than a rollout's {MAX_EPISODES} episodes")
    if not req.cited:
        raise ValueError("cited is empty: the teacher is shown the failures a proposal cites")
    failure_records(req.cited, task)
