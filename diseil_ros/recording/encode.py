"""Core types -> messages (``recording.decode`` is the other direction). No decisions are
made here."""
from __future__ import annotations

import copy
import math
from array import array
from typing import Any

import numpy as np

from diseil_ros.core.prescribe import Prescription, TeacherEdit
from diseil_ros.core.prioritize import MemoryEntry
from diseil_ros.core.records import Checkpoint, Query
from diseil_ros.core.types import Allocation, Failure, Start
from diseil_ros.msg import (Checkpoint as CheckpointMsg, Demonstration,
                            FailureMode as FailureModeMsg, FailureRecord,
                            MemoryEntry as MemoryEntryMsg, ModeSet,
                            Prescription as PrescriptionMsg, Query as QueryMsg,
                            ReasoningCall as ReasoningCallMsg, RejectedAttempt, RngState,
                            Start as StartMsg)
from diseil_ros.reasoning.client import CallRecord
from diseil_ros.recording.decode import f64
from diseil_ros.tasks.base import ExpertTrajectory
from sensor_msgs.msg import Image


def f64_field(values: Any) -> array[Any]:
    """A float64[] field value without a Python-level loop (rosidl takes array('d') as is)."""
    return _packed(values, "d", np.float64)


def f32_field(values: Any) -> array[Any]:
    return _packed(values, "f", np.float32)


def _packed(values: Any, typecode: str, dtype: Any) -> array[Any]:
    out: array[Any] = array(typecode)
    out.frombytes(np.ascontiguousarray(values, dtype=dtype).tobytes())
    return out


# images -------------------------------------------------------------------------------
def image_msg(chw: np.ndarray) -> Image:
    """(3, H, W) uint8 -> sensor_msgs/Image rgb8 (H, W, 3)."""
    c, h, w = chw.shape
    msg = Image(height=h, width=w, encoding="rgb8", is_bigendian=0, step=w * c)
    msg.data = np.ascontiguousarray(chw.transpose(1, 2, 0)).tobytes()
    return msg


def pack_observations(obs: np.ndarray, target: Any) -> None:
    """Fill the state/images fields of an ObservationBatch or Demonstration."""
    if obs.ndim == 2:
        target.state_dim = obs.shape[1]
        target.state = f32_field(obs.ravel())
    else:
        target.images = [image_msg(o) for o in obs]


# actions ---------------------------------------------------------------------------------
def pack_actions(actions: np.ndarray) -> tuple[int, array[Any]]:
    """(action_dim, row-major float64 field): discrete (B,) actions have action_dim 1."""
    acts = np.asarray(actions, float)
    return (1 if acts.ndim == 1 else acts.shape[1]), f64_field(acts.ravel())


# demonstrations -------------------------------------------------------------------------
def demonstration_msg(traj: ExpertTrajectory, round_index: int, begin: Start) -> Demonstration:
    action_dim, actions = pack_actions(traj.actions)
    msg = Demonstration(round_index=round_index, length=len(traj.actions), action_dim=action_dim,
                        expert_steps=traj.expert_steps, success=traj.success,
                        start=start_msg(begin), actions=actions)
    pack_observations(traj.observations, msg)
    if traj.states.size:
        msg.privileged_dim = traj.states.shape[1]
        msg.privileged = f64_field(np.asarray(traj.states, float).ravel())
    return msg


# failures -------------------------------------------------------------------------------
def failure_msg(f: Failure, round_index: int, eta: float) -> FailureRecord:
    return FailureRecord(
        episode_id=f.episode_id, round_index=round_index, t_star=f.t_star, crossed=f.crossed,
        episode_length=f.episode_length, eta=eta, anchor_state=f64(f.anchor_state).tolist(),
        final_state=f64(f.final_state).tolist() if f.final_state is not None else [],
        start_config=f64(f.start_config).tolist(), descriptor=f64(f.descriptor).tolist(),
        peak_loss=f.peak_loss, loss_trace=f64(f.loss_trace).tolist(),
        root_cause=f.root_cause or "", phase=f.phase or "", true_cause=f.true_cause or "",
        true_phase=f.true_phase or "", **trajectory_fields(f))


def trajectory_fields(f: Failure) -> dict[str, Any]:
    """A failure's step trajectory as FailureRecord fields (none when it has none)."""
    if f.states is None or f.actions is None:
        return {}
    states = np.asarray(f.states, float)
    action_dim, actions = pack_actions(f.actions)
    return {"state_dim": states.shape[1], "states": f64_field(states.ravel()),
            "action_dim": action_dim, "actions": actions}


def without_trajectory(record: FailureRecord) -> FailureRecord:
    """A copy of ``record`` without its step trajectory: what the clusterer and the
    prescriber are sent (they read the anchors and the loss trace only)."""
    light = copy.copy(record)
    light.state_dim, light.states, light.action_dim, light.actions = 0, array("d"), 0, array("d")
    return light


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
        target_reason=alloc.target_reason,
        context_indices=list(alloc.context), context_episode_ids=[ids[i] for i in alloc.context],
        descriptor_dim=part.standardized.shape[1], standardized=part.standardized.ravel().tolist(),
        mean=f64(part.mean).tolist(), scale=f64(part.scale).tolist())


# prescriptions --------------------------------------------------------------------------
def start_msg(s: Start) -> StartMsg:
    return StartMsg(config=f64(s.config).tolist(), from_anchor=s.from_anchor,
                    anchor_step=int(s.anchor_step),
                    anchor_state=f64(s.anchor_state).tolist() if s.anchor_state is not None else [])


def prescription_msg(p: Prescription, round_index: int) -> PrescriptionMsg:
    return PrescriptionMsg(
        round_index=round_index, prescriber=p.prescriber, kind=p.kind.value,
        cited_episode_ids=list(p.cited), start=start_msg(p.start),
        rejected=[RejectedAttempt(
            attempt=r.attempt, kind=r.kind.value if r.kind else "", cited_episode_ids=list(r.cited),
            config=list(r.config) if r.config is not None else [], check=r.check, reason=r.reason,
            teacher=r.teacher, seconds=float(r.seconds))
            for r in p.rejected],
        confidence=p.confidence if p.confidence is not None else -1, rationale=p.rationale,
        target_label=p.target_label or "", target_reason=p.target_reason,
        **teacher_edit_fields(p.teacher_edit, p.config))


def teacher_edit_fields(edit: TeacherEdit | None, config: Any) -> dict[str, Any]:
    """The Prescription message's edit fields; ``proposed_config`` is the start's own
    configuration unless a teacher edited it, so it is never an empty float64[] (which
    rosbags and Fast CDR frame differently)."""
    proposed = edit.proposed if edit is not None and edit.proposed is not None else config
    out: dict[str, Any] = {"proposed_config": [float(v) for v in proposed]}
    if edit is not None:
        out.update(edited_by=edit.edited_by, refused_edits=list(edit.refused))
    return out


def query_msg(q: Query, round_index: int) -> QueryMsg:
    return QueryMsg(round_index=round_index, signal=float(q.signal), pools=q.pools,
                    candidates=q.candidates, n_failed=q.n_failed, step=q.step,
                    episode_failed=q.episode_failed)


def reasoning_call_msg(c: CallRecord, round_index: int) -> ReasoningCallMsg:
    return ReasoningCallMsg(
        round_index=round_index, call=c.call, attempt=c.attempt, episode_ids=list(c.episode_ids),
        model=c.model, frames=list(c.frames), system_prompt=c.system_prompt,
        user_prompt=c.user_prompt, structured_output=c.structured_output,
        constraint=c.constraint, reply=c.reply, finish_reason=c.finish_reason,
        prompt_tokens=c.prompt_tokens, completion_tokens=c.completion_tokens,
        latency_s=float(c.latency_s), ok=c.ok, error=c.error, parsed=c.parsed)




# the loop's carried state ----------------------------------------------------------------
def memory_msgs(entries: list[MemoryEntry]) -> list[MemoryEntryMsg]:
    return [MemoryEntryMsg(centroid=f64(e.centroid).tolist(), mean_peak_loss=float(e.mean_peak_loss),
                           round_index=int(e.round_index)) for e in entries]


def rng_state_msg(state: dict[str, Any]) -> RngState:
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"only PCG64 streams can be recorded, got {state.get('bit_generator')!r}")
    words, low = state["state"], (1 << 64) - 1
    return RngState(bit_generator="PCG64", state_high=words["state"] >> 64,
                    state_low=words["state"] & low, increment_high=words["inc"] >> 64,
                    increment_low=words["inc"] & low, has_uint32=bool(state["has_uint32"]),
                    uinteger=int(state["uinteger"]))


def checkpoint_msg(c: Checkpoint) -> CheckpointMsg:
    rows = np.asarray(c.method_state, float)
    return CheckpointMsg(
        rounds_done=c.rounds_done, demonstrations_used=c.demonstrations_used, eta=float(c.eta),
        resets_rng=rng_state_msg(c.resets_rng), method_rng=rng_state_msg(c.method_rng),
        memory=memory_msgs(c.memory), method_state_width=rows.shape[1] if rows.ndim == 2 else 0,
        method_state=f64_field(rows.ravel()))
