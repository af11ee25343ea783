"""Messages -> core types, by attribute access only: the same functions decode the live
messages in the nodes and the messages a replay reads from a bag (mcap_ros2 objects), so
this module needs no ROS build. ``recording.encode`` holds the other direction."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from diseil_ros.core.prescribe import Kind, Prescription, Rejection, TeacherEdit
from diseil_ros.core.prioritize import MemoryEntry
from diseil_ros.core.records import Checkpoint, Query
from diseil_ros.core.types import Allocation, Failure, FailureMode, Partition, Start
from diseil_ros.tasks.base import ExpertTrajectory


def f64(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=float)


def rows(flat: Any, width: int, names: tuple[str, str] | None = None) -> np.ndarray:
    """``flat`` as rows of ``width``; ``names`` (the values' field, the width's field) name
    them in the error a zero width with values gets."""
    arr = np.asarray(flat, dtype=float)
    if width == 0:
        if arr.size and names is None:
            raise ValueError(f"{arr.size} values with a row width of 0")
        if arr.size and names is not None:
            raise ValueError(f"{names[1]} is 0, but {names[0]} holds {arr.size} values")
        return arr.reshape(0, 0)
    if arr.size % width:
        raise ValueError(f"{arr.size} values do not form rows of {width}")
    return arr.reshape(-1, width)


def image_hwc(msg: Any) -> np.ndarray:
    """A sensor_msgs/Image as (height, width, 3) uint8, or a ValueError naming the field."""
    if msg.encoding != "rgb8":
        raise ValueError(f"expected rgb8 images, got {msg.encoding!r}")
    data = bytes(msg.data)
    if msg.height * msg.width * 3 != len(data):
        raise ValueError(f"an rgb8 image of {msg.height} x {msg.width} holds "
                         f"{msg.height * msg.width * 3} bytes of data, got {len(data)}")
    return np.frombuffer(data, dtype=np.uint8).reshape(msg.height, msg.width, 3)


def image_array(msg: Any) -> np.ndarray:
    return image_hwc(msg).transpose(2, 0, 1).copy()


def unpack_observations(source: Any) -> np.ndarray:
    if source.images:
        pictures = [image_array(m) for m in source.images]
        if len({p.shape for p in pictures}) > 1:
            raise ValueError(f"images of different sizes: {sorted({p.shape for p in pictures})}")
        return np.stack(pictures)
    if source.state_dim == 0 and len(source.state):
        raise ValueError(f"{len(source.state)} state values with state_dim 0")
    if source.state_dim and len(source.state) % source.state_dim:
        raise ValueError(f"{len(source.state)} state values do not make rows of "
                         f"state_dim {source.state_dim}")
    n = len(source.state) // source.state_dim if source.state_dim else 0
    return np.asarray(source.state, np.float32).reshape(n, source.state_dim)


def unpack_actions(flat: Any, action_dim: int) -> np.ndarray:
    """The inverse of ``pack_actions``: action_dim 1 is a discrete task's (B,) integers
    (every continuous task here has 6 or 7 action dimensions), else (B, action_dim)."""
    acts = np.asarray(flat, float)
    if action_dim == 1:
        return acts.astype(np.int64)
    if action_dim == 0 or len(acts) % action_dim:
        raise ValueError(f"{len(acts)} action values do not make rows of {action_dim}")
    return acts.reshape(-1, action_dim)


def trajectory(msg: Any) -> ExpertTrajectory:
    obs = unpack_observations(msg)
    actions = unpack_actions(msg.actions, msg.action_dim)
    if len(obs) != len(actions):
        raise ValueError(f"a demonstration has {len(obs)} observations but {len(actions)} actions")
    states = rows(msg.privileged, msg.privileged_dim)
    if states.size and len(states) != len(actions):
        raise ValueError(f"a demonstration has {len(actions)} actions but {len(states)} states")
    return ExpertTrajectory(obs, actions, bool(msg.success), states)


def failure(msg: Any) -> Failure:
    if len(msg.loss_trace) == 0 or len(msg.descriptor) == 0:
        raise ValueError(f"failure record of episode {msg.episode_id} has no loss trace or descriptor")
    if msg.t_star >= len(msg.loss_trace):
        raise ValueError(f"episode {msg.episode_id}: t*={msg.t_star} is past its "
                         f"{len(msg.loss_trace)}-step loss trace")
    return Failure(episode_id=msg.episode_id, start_config=f64(msg.start_config),
                   loss_trace=f64(msg.loss_trace), t_star=msg.t_star, crossed=msg.crossed,
                   anchor_state=f64(msg.anchor_state), descriptor=f64(msg.descriptor),
                   episode_length=msg.episode_length, root_cause=msg.root_cause or None,
                   phase=msg.phase or None,
                   true_cause=getattr(msg, "true_cause", "") or None,  # older bags lack it
                   true_phase=getattr(msg, "true_phase", "") or None,
                   final_state=f64(msg.final_state) if len(msg.final_state) else None,
                   **failure_trajectory(msg))


def failure_trajectory(msg: Any) -> dict[str, np.ndarray]:
    """A FailureRecord's step trajectory as Failure fields ({} when it carries none)."""
    if not len(getattr(msg, "states", ())):
        return {}
    states, actions = rows(msg.states, msg.state_dim), unpack_actions(msg.actions, msg.action_dim)
    if not len(states) == len(actions) == len(msg.loss_trace):
        raise ValueError(f"episode {msg.episode_id}: {len(states)} states and {len(actions)} "
                         f"actions for a {len(msg.loss_trace)}-step loss trace")
    return {"states": states, "actions": actions}


def allocation(msg: Any) -> Allocation:
    if not msg.modes:
        raise ValueError("a mode set needs at least one mode")
    modes = [FailureMode(
        index=m.mode_index, members=[int(i) for i in m.member_indices], centroid=f64(m.centroid),
        standardized_centroid=f64(m.standardized_centroid), mean_peak_loss=m.mean_peak_loss,
        representative=m.representative_index, label=m.label or None,
        adjusted_severity=None if math.isnan(m.adjusted_severity) else m.adjusted_severity)
        for m in msg.modes]
    by_index = {m.index: m for m in modes}
    if msg.target_mode_index not in by_index or msg.largest_mode_index not in by_index:
        raise ValueError("the mode set's target or largest mode index names no mode")
    part = Partition(
        modes=modes, standardized=rows(msg.standardized, msg.descriptor_dim), mean=f64(msg.mean),
        scale=f64(msg.scale), k=msg.k, clustered=msg.clustered,
        silhouette=None if math.isnan(msg.silhouette) else msg.silhouette,
        silhouette_by_k=dict(zip((int(k) for k in msg.silhouette_k), msg.silhouette_scores)))
    return Allocation(part, by_index[msg.target_mode_index], by_index[msg.largest_mode_index],
                      [int(i) for i in msg.context_indices], msg.target_reason)


def start(msg: Any) -> Start:
    return Start(f64(msg.config), f64(msg.anchor_state) if msg.from_anchor else None,
                 int(msg.anchor_step))


def prescription(msg: Any) -> Prescription:
    return Prescription(
        kind=Kind(msg.kind), cited=tuple(int(c) for c in msg.cited_episode_ids),
        start=start(msg.start), prescriber=msg.prescriber,
        rejected=[Rejection(r.attempt, r.check, r.reason, Kind(r.kind) if r.kind else None,
                            tuple(int(c) for c in r.cited_episode_ids),
                            tuple(r.config) if len(r.config) else None,
                            getattr(r, "teacher", ""), float(getattr(r, "seconds", 0.0)))
                  for r in msg.rejected],
        confidence=None if msg.confidence < 0 else msg.confidence, rationale=msg.rationale,
        target_label=msg.target_label or None, target_reason=msg.target_reason,
        teacher_edit=teacher_edit(msg))


def teacher_edit(msg: Any) -> TeacherEdit | None:
    """A Prescription message's teacher edit; None in bags recorded before it was kept."""
    edited_by, refused = getattr(msg, "edited_by", ""), list(getattr(msg, "refused_edits", []))
    if not edited_by and not refused:
        return None
    proposed = list(getattr(msg, "proposed_config", [])) if edited_by else []  # else the start's
    return TeacherEdit(edited_by, tuple(float(v) for v in proposed) if proposed else None,
                       tuple(str(r) for r in refused))


def query(msg: Any) -> Query:
    # bags recorded before the query carried its step and outcome read as step 0, not failed
    return Query(float(msg.signal), int(msg.pools), int(msg.candidates), int(msg.n_failed),
                 int(getattr(msg, "step", 0)), bool(getattr(msg, "episode_failed", False)))


def memory_entries(msgs: Any) -> list[MemoryEntry]:
    return [MemoryEntry(f64(m.centroid), float(m.mean_peak_loss), int(m.round_index))
            for m in msgs]


def rng_state(msg: Any) -> dict[str, Any]:
    """A numpy PCG64 ``bit_generator.state`` from its RngState message."""
    if msg.bit_generator != "PCG64":
        raise ValueError(f"only PCG64 streams are recorded, got {msg.bit_generator!r}")
    return {"bit_generator": "PCG64",
            "state": {"state": (int(msg.state_high) << 64) | int(msg.state_low),
                      "inc": (int(msg.increment_high) << 64) | int(msg.increment_low)},
            "has_uint32": int(bool(msg.has_uint32)), "uinteger": int(msg.uinteger)}


def checkpoint(msg: Any) -> Checkpoint:
    return Checkpoint(
        rounds_done=int(msg.rounds_done), demonstrations_used=int(msg.demonstrations_used),
        eta=float(msg.eta), resets_rng=rng_state(msg.resets_rng),
        method_rng=rng_state(msg.method_rng), memory=memory_entries(msg.memory),
        method_state=rows(msg.method_state, msg.method_state_width))
