"""Messages <-> core types. No decisions are made here."""
from __future__ import annotations

import math
from array import array

import numpy as np

from diseil_ros.core.prescribe import Kind, Prescription, Rejection
from diseil_ros.core.types import Allocation, Failure, FailureMode, Partition
from diseil_ros.msg import (Demonstration, FailureMode as FailureModeMsg, FailureRecord, ModeSet,
                            Prescription as PrescriptionMsg, ReasoningCall as ReasoningCallMsg,
                            RejectedAttempt)
from diseil_ros.reasoning.client import CallRecord
from diseil_ros.tasks.base import ExpertTrajectory
from sensor_msgs.msg import Image


def f64(values) -> np.ndarray:
    return np.asarray(values, dtype=float)


def f64_field(values) -> array:
    """A float64[] field value without a Python-level loop (rosidl takes array('d') as is)."""
    out = array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def f32_field(values) -> array:
    out = array("f")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float32).tobytes())
    return out


def rows(flat, width: int) -> np.ndarray:
    arr = np.asarray(flat, dtype=float)
    if width == 0:
        return arr.reshape(0, 0)
    if arr.size % width:
        raise ValueError(f"{arr.size} values do not form rows of {width}")
    return arr.reshape(-1, width)


# images -------------------------------------------------------------------------------
def image_msg(chw: np.ndarray) -> Image:
    """(3, H, W) uint8 -> sensor_msgs/Image rgb8 (H, W, 3)."""
    c, h, w = chw.shape
    msg = Image(height=h, width=w, encoding="rgb8", is_bigendian=0, step=w * c)
    msg.data = np.ascontiguousarray(chw.transpose(1, 2, 0)).tobytes()
    return msg


def image_array(msg: Image) -> np.ndarray:
    if msg.encoding != "rgb8":
        raise ValueError(f"expected rgb8 images, got {msg.encoding!r}")
    hwc = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)
    return hwc.transpose(2, 0, 1).copy()


def pack_observations(obs: np.ndarray, target) -> None:
    """Fill the state/images fields of an ObservationBatch or Demonstration."""
    if obs.ndim == 2:
        target.state_dim = obs.shape[1]
        target.state = f32_field(obs.ravel())
    else:
        target.images = [image_msg(o) for o in obs]


def unpack_observations(source) -> np.ndarray:
    if source.images:
        return np.stack([image_array(m) for m in source.images])
    n = len(source.state) // source.state_dim if source.state_dim else 0
    return np.asarray(source.state, np.float32).reshape(n, source.state_dim)


# actions ---------------------------------------------------------------------------------
def pack_actions(actions: np.ndarray) -> tuple[int, array]:
    """(action_dim, row-major float64 field): discrete (B,) actions have action_dim 1."""
    acts = np.asarray(actions, float)
    return (1 if acts.ndim == 1 else acts.shape[1]), f64_field(acts.ravel())


def unpack_actions(flat, action_dim: int) -> np.ndarray:
    """The inverse of ``pack_actions``: action_dim 1 is a discrete task's (B,) integers
    (every continuous task here has 6 or 7 action dimensions), else (B, action_dim)."""
    acts = np.asarray(flat, float)
    if action_dim == 1:
        return acts.astype(np.int64)
    if action_dim == 0 or len(acts) % action_dim:
        raise ValueError(f"{len(acts)} action values do not make rows of {action_dim}")
    return acts.reshape(-1, action_dim)


# demonstrations -------------------------------------------------------------------------
def demonstration_msg(traj: ExpertTrajectory, round_index: int, from_anchor: bool,
                      start: np.ndarray) -> Demonstration:
    action_dim, actions = pack_actions(traj.actions)
    msg = Demonstration(round_index=round_index, length=len(traj.actions), action_dim=action_dim,
                        expert_steps=traj.expert_steps, success=traj.success,
                        from_anchor=from_anchor, start=f64(start).tolist(), actions=actions)
    pack_observations(traj.observations, msg)
    return msg


def trajectory(msg: Demonstration) -> ExpertTrajectory:
    obs = unpack_observations(msg)
    actions = unpack_actions(msg.actions, msg.action_dim)
    if len(obs) != len(actions):
        raise ValueError(f"a demonstration has {len(obs)} observations but {len(actions)} actions")
    return ExpertTrajectory(obs, actions, bool(msg.success))


# failures -------------------------------------------------------------------------------
def failure_msg(f: Failure, round_index: int, eta: float) -> FailureRecord:
    return FailureRecord(
        episode_id=f.episode_id, round_index=round_index, t_star=f.t_star, crossed=f.crossed,
        episode_length=f.episode_length, eta=eta, anchor_state=f64(f.anchor_state).tolist(),
        final_state=f64(f.final_state).tolist() if f.final_state is not None else [],
        start_config=f64(f.start_config).tolist(), descriptor=f64(f.descriptor).tolist(),
        peak_loss=f.peak_loss, loss_trace=f64(f.loss_trace).tolist(),
        root_cause=f.root_cause or "", phase=f.phase or "")


def failure(msg: FailureRecord) -> Failure:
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
                   final_state=f64(msg.final_state) if len(msg.final_state) else None)


# modes ----------------------------------------------------------------------------------
def mode_set_msg(alloc: Allocation, failures: list[Failure], round_index: int) -> ModeSet:
    part = alloc.partition
    ids = [f.episode_id for f in failures]
    modes = [FailureModeMsg(
        mode_index=m.index, member_indices=list(m.members),
        member_episode_ids=[ids[i] for i in m.members], centroid=f64(m.centroid).tolist(),
        standardized_centroid=f64(m.standardized_centroid).tolist(),
        mean_peak_loss=m.mean_peak_loss,
        adjusted_severity=m.adjusted_severity if m.adjusted_severity is not None else math.nan,
        representative_index=m.representative, representative_episode_id=ids[m.representative],
        label=m.label or "") for m in part.modes]
    return ModeSet(
        round_index=round_index, n_failures=len(failures), k=part.k, clustered=part.clustered,
        silhouette=part.silhouette if part.silhouette is not None else math.nan,
        silhouette_k=list(part.silhouette_by_k), silhouette_scores=list(part.silhouette_by_k.values()),
        modes=modes, largest_mode_index=alloc.largest.index, target_mode_index=alloc.target.index,
        context_indices=list(alloc.context), context_episode_ids=[ids[i] for i in alloc.context],
        descriptor_dim=part.standardized.shape[1], standardized=part.standardized.ravel().tolist(),
        mean=f64(part.mean).tolist(), scale=f64(part.scale).tolist())


def allocation(msg: ModeSet) -> Allocation:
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
                      [int(i) for i in msg.context_indices])


# prescriptions --------------------------------------------------------------------------
def prescription_msg(p: Prescription, round_index: int, target_label: str | None = None) -> PrescriptionMsg:
    return PrescriptionMsg(
        round_index=round_index, prescriber=p.prescriber, kind=p.kind.value,
        cited_episode_ids=list(p.cited), config=f64(p.config).tolist(), from_anchor=p.from_anchor,
        anchor_step=p.anchor_step,
        anchor_state=f64(p.anchor_state).tolist() if p.anchor_state is not None else [],
        rejected=[RejectedAttempt(
            attempt=r.attempt, kind=r.kind.value if r.kind else "", cited_episode_ids=list(r.cited),
            config=list(r.config) if r.config is not None else [], check=r.check, reason=r.reason)
            for r in p.rejected],
        confidence=p.confidence if p.confidence is not None else -1, rationale=p.rationale,
        target_label=target_label or "")


def reasoning_call_msg(c: CallRecord, round_index: int) -> ReasoningCallMsg:
    return ReasoningCallMsg(
        round_index=round_index, call=c.call, attempt=c.attempt, episode_ids=list(c.episode_ids),
        model=c.model, frames=list(c.frames), system_prompt=c.system_prompt,
        user_prompt=c.user_prompt, structured_output=c.structured_output,
        constraint=c.constraint, reply=c.reply, finish_reason=c.finish_reason,
        prompt_tokens=c.prompt_tokens, completion_tokens=c.completion_tokens,
        latency_s=float(c.latency_s), ok=c.ok, error=c.error, parsed=c.parsed)


def prescription(msg: PrescriptionMsg) -> Prescription:
    return Prescription(
        kind=Kind(msg.kind), cited=tuple(int(c) for c in msg.cited_episode_ids),
        config=f64(msg.config), from_anchor=msg.from_anchor,
        anchor_state=f64(msg.anchor_state) if msg.from_anchor else None,
        anchor_step=msg.anchor_step, prescriber=msg.prescriber,
        rejected=[Rejection(r.attempt, r.check, r.reason, Kind(r.kind) if r.kind else None,
                            tuple(int(c) for c in r.cited_episode_ids),
                            tuple(r.config) if len(r.config) else None) for r in msg.rejected],
        confidence=None if msg.confidence < 0 else msg.confidence, rationale=msg.rationale)
