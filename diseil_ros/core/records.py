"""What a run records: one ``RoundRecord`` per round and the ``RunSummary`` (summary.json).

Both are built here and only here, from the round's core types: the runner builds them
as it goes (in process or through the graph), and a replay decodes the bags back into the
same core types and calls the same builders, so the three summaries agree field for field
apart from timings and run ids. This module is the schema of summary.json.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Literal, Protocol, cast
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict

from diseil_ros.core.budget import Budget, BudgetUnit
from diseil_ros.core.causes import cause_counts, chance_purity, purity
from diseil_ros.core.prescribe import Kind, Prescription
from diseil_ros.core.prioritize import MemoryEntry
from diseil_ros.core.types import Allocation, Failure


class CallCost(Protocol):
    """The fields of a model call the summary counts (a CallRecord or its message)."""

    ok: bool
    prompt_tokens: int
    completion_tokens: int
    latency_s: float


@dataclass(frozen=True)
class HeldOut:
    """The held-out evaluation of a round's policy: one outcome per start, in order, and
    (graph) the Evaluation message as it was published, for the round's bag (in process
    the recorder builds it from the outcomes)."""

    successes: tuple[bool, ...]
    sent: object | None = None

    @property
    def success_rate(self) -> float:
        return sum(self.successes) / len(self.successes) if self.successes else 0.0


@dataclass
class Checkpoint:
    """What the round loop carries from a finished round into the next beyond D and the
    round records: with it a resumed run continues exactly where it stopped (Checkpoint.msg,
    one in every round's bag)."""

    rounds_done: int
    demonstrations_used: int
    eta: float  # the threshold the next round flags with
    resets_rng: dict[str, Any]  # numpy bit_generator.state of the fresh-reset stream
    method_rng: dict[str, Any]  # ... of the method's stream
    memory: list[MemoryEntry]  # the cluster memory M
    method_state: np.ndarray  # (n, w): what the method carries (AcquisitionMethod.state)


@dataclass(frozen=True)
class Query:
    """What a watched rollout found: a gate's query, or STAGGER's labelled states.

    ``signal`` is the gate's signal at the queried step (STAGGER: the highest entropy);
    ``pools`` how many pools were rolled out; ``candidates`` the episodes whose gate fired
    in that pool (STAGGER: the states labelled); ``n_failed`` the failed episodes of it;
    ``step`` the queried step; ``episode_failed`` whether the queried episode failed when
    the learner was left to finish it (the gate's precision, read per round).
    """

    signal: float
    pools: int
    candidates: int
    n_failed: int
    step: int = 0
    episode_failed: bool = False


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RejectedRecord(_Record):
    attempt: int
    check: str
    reason: str
    kind: Kind | None
    cited: list[int]
    teacher: str | None = None  # check teacher: who declined
    seconds: float | None = None  # check teacher: the decision's seconds


class ReasoningCost(_Record):
    calls: int
    failed_calls: int
    prompt_tokens: int
    completion_tokens: int
    model_seconds: float


class RoundTimings(_Record):
    """Wall seconds of a round: shared by every method (fit + held-out evaluation), the
    expert's, the screening (or watched) rollouts, and the method's own work."""

    shared_seconds: float
    fit_seconds: float
    expert_seconds: float
    rollout_seconds: float
    method_seconds: float
    teacher_seconds: float = 0.0  # the teacher's: request shown -> demonstration ended
    decision_seconds: float = 0.0  # the teacher's: request shown -> answer
    declined_seconds: float = 0.0  # the teacher's, on the proposals they declined this round

    @property
    def teacher_spent(self) -> float:
        """The teacher's seconds a ``teacher_seconds`` budget spends on the round: the
        demonstration's and the declined proposals' (a decline takes the teacher's time as a
        demonstration does; were it free, declining would stretch the budget)."""
        return self.teacher_seconds + self.declined_seconds


class RoundRecord(_Record):
    """One round. Fields a method does not produce are null: the allocation fields are
    DISEIL's, ``gate_signal`` / ``pools`` / ``queried_episodes`` a gate's, ``queries`` /
    ``max_entropy`` STAGGER's; ``n_failures`` is null where failures are not flagged."""

    round: int
    n_failures: int | None
    n_crossed: int | None
    k: int | None
    clustered: bool | None
    silhouette: float | None
    mode_sizes: list[int] | None
    largest_mode_size: int | None
    target_mode_index: int | None
    target_mode_size: int | None
    target_mean_peak_loss: float | None
    target_adjusted_severity: float | None
    target_mode_label: str | None
    context_episode_ids: list[int] | None
    prescription_kind: Kind
    prescriber: str
    cited_episode_ids: list[int]
    start_config: list[float]
    anchor_step: int | None
    confidence: int | None
    rejected: list[RejectedRecord]
    reasoning: ReasoningCost | None
    gate_signal: float | None
    pools: int | None
    queried_episodes: int | None
    queries: int | None
    max_entropy: float | None
    eta: float  # the threshold this round's failures were flagged with
    goodness: float  # mean per-step loss of the round's policy on the new demonstration
    expert_steps: int
    expert_success: bool
    taught_by: str = "scripted"  # the scripted oracle, or the teacher who demonstrated
    success_rate: float  # held-out success after this round's refit
    timings: RoundTimings
    # ground-truth failure causes (Task.failure_cause; null where the task has no oracle):
    failure_causes: dict[str, int] | None = None  # of the round's failures
    cited_causes: list[str] | None = None  # of the failures the prescription cites
    target_mode_causes: dict[str, int] | None = None  # of the target mode's members
    cause_purity: float | None = None  # A13's purity of the modes (clustered rounds)
    cause_purity_chance: float | None = None  # the same sizes, labels dealt at random
    # why: the target mode's choice (prioritize.target_reason) and the prescriber's words
    target_reason: str | None = None
    rationale: str | None = None
    # a consulted teacher's edits: who edited the start, the proposal's configuration before
    # it, and each edit a check refused ("check: reason"); null where none was made
    edited_by: str | None = None
    proposed_config: list[float] | None = None
    refused_edits: list[str] | None = None
    # a gate's or STAGGER's query: its step, and whether the learner failed that episode
    query_step: int | None = None
    queried_episode_failed: bool | None = None


class Fairness(_Record):
    """What every method of a comparison must share per seed (analysis checks it)."""

    d0_sha: str
    heldout_sha: str
    expert: str
    policy: str


class RunStart(_Record):
    """What a run is, known before its first round (RunInfo in every bag)."""

    run_id: str
    task: str
    obs: str
    method: str
    seed: int
    budget: int
    d0_size: int
    heldout_size: int
    fairness: Fairness
    budget_unit: str = "demonstrations"  # what ``budget`` counts (core.budget)
    config: dict[str, Any]
    versions: dict[str, str]


class RunEnd(_Record):
    """How a run ended. ``round`` is the round it ended in: the last round for a completed
    run, the round that found nothing to correct for one stopped early, and the round in
    progress (whose bag is missing) for one interrupted (Ctrl-C, SIGTERM) or crashed."""

    status: Literal["completed", "stopped_early", "interrupted", "crashed"]
    round: int
    reason: str | None = None


SUMMARY_SCHEMA = 2
"""summary.json's layout version: 1 is every summary written before the field was (read as
1), 2 the first to write it. Raise it when a field changes meaning or goes away (a new
optional field, read as null from older summaries, needs no new version)."""


def read_summary(text: str, where: str = "summary.json") -> dict[str, Any]:
    """A summary.json's data, refused when a newer diseil_ros wrote it."""
    summary: dict[str, Any] = json.loads(text)
    version = summary.get("schema_version", 1)
    if not isinstance(version, int) or not 1 <= version <= SUMMARY_SCHEMA:
        raise ValueError(f"{where} has schema_version {version!r}; this diseil_ros reads 1 to "
                         f"{SUMMARY_SCHEMA} (a newer version wrote it: update diseil_ros)")
    return summary


class RunSummary(RunStart):
    """summary.json: what the run is, then what it did."""

    schema_version: int = 1  # SUMMARY_SCHEMA when written; 1 where a summary has none
    initial_success_rate: float
    final_success_rate: float
    success_curve: list[float]  # held-out success after 0..n demonstrations
    demonstrations_used: int
    expert_steps: list[int]
    total_expert_steps: int
    stopped_early: str | None
    ended: RunEnd | None = None  # None in summaries written before it was recorded
    rounds: list[RoundRecord]
    initial_shared_seconds: float
    wall_seconds: float


TIMING_FIELDS = ("initial_shared_seconds", "wall_seconds", "run_id")
"""Summary fields that differ between two runs making the same decisions (with every
round's ``timings`` and ``reasoning.model_seconds``)."""


def reasoning_cost(calls: Sequence[CallCost]) -> ReasoningCost | None:
    if not calls:
        return None
    return ReasoningCost(
        calls=len(calls), failed_calls=sum(not c.ok for c in calls),
        prompt_tokens=sum(int(c.prompt_tokens) for c in calls),
        completion_tokens=sum(int(c.completion_tokens) for c in calls),
        model_seconds=float(sum(float(c.latency_s) for c in calls)))


def round_record(round_index: int, prescription: Prescription, *, eta: float,
                 goodness: float, expert_steps: int, expert_success: bool,
                 success_rate: float, timings: RoundTimings, taught_by: str = "scripted",
                 failures: Sequence[Failure] | None = None,
                 allocation: Allocation | None = None, calls: Sequence[CallCost] = (),
                 query: Query | None = None) -> RoundRecord:
    """The record of one round from what the method decided and what followed."""
    fields: dict[str, Any] = {name: None for name in RoundRecord.model_fields}
    if failures is not None:
        fields.update(n_failures=len(failures), n_crossed=int(sum(f.crossed for f in failures)),
                      **cause_fields(failures, prescription, allocation))
    if allocation is not None:
        partition, target = allocation.partition, allocation.target
        ids = [f.episode_id for f in failures or ()]
        fields.update(
            k=partition.k, clustered=partition.clustered, silhouette=partition.silhouette,
            mode_sizes=[m.size for m in partition.modes],
            largest_mode_size=allocation.largest.size, target_mode_index=target.index,
            target_mode_size=target.size, target_mean_peak_loss=float(target.mean_peak_loss),
            target_adjusted_severity=target.adjusted_severity,
            target_mode_label=prescription.target_label,
            target_reason=allocation.target_reason or None,
            context_episode_ids=[ids[i] for i in allocation.context])
    if query is not None and prescription.kind is Kind.STATES:
        fields.update(n_failures=query.n_failed, queries=query.candidates,
                      max_entropy=query.signal)
    elif query is not None:
        fields.update(gate_signal=query.signal, pools=query.pools,
                      queried_episodes=query.candidates)
    if query is not None:
        fields.update(query_step=query.step, queried_episode_failed=query.episode_failed)
    if (edit := prescription.teacher_edit) is not None:
        fields.update(edited_by=edit.edited_by or None, refused_edits=list(edit.refused) or None,
                      proposed_config=list(edit.proposed) if edit.proposed is not None else None)
    fields.update(
        round=round_index, prescription_kind=prescription.kind,
        prescriber=prescription.prescriber, cited_episode_ids=[int(c) for c in prescription.cited],
        start_config=[float(v) for v in prescription.config],
        anchor_step=int(prescription.anchor_step) if prescription.from_anchor else None,
        confidence=prescription.confidence, rationale=prescription.rationale or None,
        rejected=[RejectedRecord(attempt=r.attempt, check=r.check, reason=r.reason,
                                 kind=r.kind, cited=list(r.cited),
                                 **({"teacher": r.teacher or None, "seconds": r.seconds}
                                    if r.check == "teacher" else {}))
                  for r in prescription.rejected],
        reasoning=reasoning_cost(calls), eta=float(eta), goodness=float(goodness),
        expert_steps=int(expert_steps), expert_success=bool(expert_success),
        taught_by=taught_by or "scripted", success_rate=float(success_rate), timings=timings)
    return RoundRecord(**fields)


def cause_fields(failures: Sequence[Failure], prescription: Prescription,
                 allocation: Allocation | None) -> dict[str, Any]:
    """The round's ground-truth cause fields (all null when no failure is labelled)."""
    labels = [f.true_cause for f in failures]
    if not any(labels):
        return {}
    by_id = {f.episode_id: f.true_cause for f in failures}
    out: dict[str, Any] = {
        "failure_causes": cause_counts(labels),
        "cited_causes": [by_id.get(int(c)) or "" for c in prescription.cited]}
    if allocation is not None:
        out["target_mode_causes"] = cause_counts([labels[i] for i in allocation.target.members])
        if allocation.partition.clustered:
            clusters = [[labels[i] for i in m.members] for m in allocation.partition.modes]
            found = purity(clusters)
            out["cause_purity"] = found.purity if found else None
            out["cause_purity_chance"] = chance_purity(clusters)
    return out


def run_summary(start: RunStart, rounds: Sequence[RoundRecord], initial_success_rate: float,
                initial_shared_seconds: float, wall_seconds: float,
                stopped_early: str | None, ended: RunEnd | None = None) -> RunSummary:
    """The summary; ``ended`` defaults to a run that finished its rounds (completed, or
    stopped early when ``stopped_early`` says why)."""
    curve = [float(initial_success_rate)] + [r.success_rate for r in rounds]
    steps = [r.expert_steps for r in rounds]
    if ended is None:
        ended = (RunEnd(status="stopped_early", round=len(rounds) + 1, reason=stopped_early)
                 if stopped_early else RunEnd(status="completed", round=len(rounds)))
    return RunSummary(
        **dict(start), schema_version=SUMMARY_SCHEMA,
        initial_success_rate=curve[0], final_success_rate=curve[-1],
        success_curve=curve, demonstrations_used=len(rounds), expert_steps=steps,
        total_expert_steps=sum(steps), stopped_early=stopped_early, ended=ended,
        rounds=list(rounds),
        initial_shared_seconds=float(initial_shared_seconds), wall_seconds=float(wall_seconds))


def budget_spent_by(start: RunStart, rounds: Sequence[RoundRecord]) -> Budget:
    """The run's budget with its finished rounds spent."""
    return Budget(start.budget, cast(BudgetUnit, start.budget_unit),
                  [r.expert_steps for r in rounds], [r.timings.teacher_spent for r in rounds])


def decisions(summary: RunSummary | dict[str, Any]) -> dict[str, Any]:
    """A summary (or its JSON data, as read from summary.json) without its timings and run
    id, as JSON data: what two runs of the same seed must agree on."""
    if isinstance(summary, RunSummary):
        summary = summary.model_dump(mode="json")
    # the versions say where a run was made (the sources' commit), not what it decided
    out = {k: v for k, v in summary.items() if k not in (*TIMING_FIELDS, "versions")}
    rounds = []
    for r in summary["rounds"]:
        r = {k: v for k, v in r.items() if k != "timings"}
        if r.get("reasoning"):
            r["reasoning"] = {k: v for k, v in r["reasoning"].items() if k != "model_seconds"}
        rounds.append(r)
    out["rounds"] = rounds
    return out
