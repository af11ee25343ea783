"""The reasoning stack around one round: perceive and label the cited failures, name the
target mode, and write the prescription, behind the core's ``Prescriber`` interface.

Per round, for each failure of the context set S: one perception call (the VLM, three
frames; skipped under A5) and one labelling call (the PM, strict JSON over the store's
vocabularies). The target mode is named by the majority root-cause label of its labelled
members. Then one prescription call per attempt of the propose-verify-revise loop. A
failed call or an invalid reply never stops the round: the failure stays unlabelled, or the
attempt is rejected with the reason, and after J_max rejections the core falls back.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from diseil_ros.config import PrescribeConfig, ReasoningConfig
from diseil_ros.constraints.render import render_store
from diseil_ros.core.prescribe import (Prescriber, Proposal, ProposalError, PrescriptionRequest,
                                       Rejection, RepresentativePrescriber)
from diseil_ros.core.partition import majority_label
from diseil_ros.core.types import Failure, FailureMode
from diseil_ros.reasoning import prompts
from diseil_ros.reasoning.client import CallRecord, ModelClient, ModelError, Structured
from diseil_ros.reasoning.frames import failure_frames, key_states
from diseil_ros.reasoning.replies import (FailureLabel, ReplyError, decision_constraint,
                                          label_schema, parse_label, parse_prescription)
from diseil_ros.tasks.base import Task


class ReasoningStack:
    """The VLM and PM calls of a round; ``transcript`` holds every call since ``begin_round``."""

    def __init__(self, task: Task[Any], cfg: ReasoningConfig, client: ModelClient | None = None) -> None:
        self.task, self.cfg = task, cfg
        self.client = client or ModelClient(cfg)
        md = task.store.metadata
        self.root_causes, self.phases = list(md.root_causes), list(md.phases)
        self.kag_text = render_store(task.store) if cfg.use_constraints else ""
        self.transcript: list[CallRecord] = []
        self.reports: dict[int, str] = {}
        self.labels: dict[int, FailureLabel] = {}
        self._round: int | None = None

    def begin_round(self, round_index: int) -> None:
        self._round = round_index
        self.transcript, self.reports, self.labels = [], {}, {}

    # perception and labelling --------------------------------------------------------
    def geometry(self, failure: Failure) -> str:
        start, at_t, end = key_states(self.task, failure)
        return (f"start: {self.task.describe_state(start)}; at t*={failure.t_star}/"
                f"{failure.episode_length}: {self.task.describe_state(at_t)}; "
                f"end: {self.task.describe_state(end)}")

    def perceive(self, failure: Failure) -> str:
        """The VLM's description of one failure, or the geometry alone without a VLM."""
        if not self.cfg.use_vlm:
            return f"none (no vision-language model); geometry: {self.geometry(failure)}"
        names, pngs = failure_frames(self.task, failure)
        record = CallRecord("perception", self.cfg.vlm_model, prompts.PERCEPTION_SYSTEM,
                            prompts.perception_user(self.task.store.metadata.description),
                            [failure.episode_id], frames=names)
        self.transcript.append(record)
        try:
            report = self.client.complete(record, self.cfg.max_tokens_perception, pngs).strip()
        except ModelError as err:
            return f"none (the vision-language call failed: {err}); geometry: {self.geometry(failure)}"
        record.parsed = f"{len(report.split())} words"
        return report

    def label(self, failure: Failure, report: str) -> FailureLabel | None:
        record = CallRecord(
            "labelling", self.cfg.pm_model, prompts.LABELLING_SYSTEM,
            prompts.labelling_user(self.task.store.metadata.description, self.kag_text, report,
                                   self.root_causes, self.phases), [failure.episode_id])
        self.transcript.append(record)
        structured = Structured(json_schema=label_schema(self.root_causes, self.phases),
                                schema_name="failure_label")
        try:
            text = self.client.complete(record, self.cfg.max_tokens_labelling, (), structured)
            label = parse_label(text, self.root_causes, self.phases)
        except (ModelError, ReplyError) as err:
            record.ok, record.error = False, record.error or str(err)
            return None
        record.parsed = f"root_cause={label.root_cause} phase={label.phase}"
        return label

    def analyse(self, request: PrescriptionRequest) -> None:
        """Perceive and label every failure of S once per round; name the target mode."""
        if self._round != request.round_index:
            self.begin_round(request.round_index)
        for failure in request.context:
            if failure.episode_id in self.reports:
                continue
            report = self.perceive(failure)
            self.reports[failure.episode_id] = report
            label = self.label(failure, report)
            if label is not None:
                self.labels[failure.episode_id] = label
                failure.root_cause, failure.phase = label.root_cause, label.phase
        request.target_label = mode_name(request.target, request.failures)

    # prescription --------------------------------------------------------------------
    def cluster_summary(self, request: PrescriptionRequest) -> str:
        target = request.target
        centroid = ", ".join(f"{v:.3f}" for v in target.centroid)
        severity = "" if target.adjusted_severity is None else \
            f", memory-adjusted severity {target.adjusted_severity:.4f}"
        return (f"mode {target.index} '{request.target_label or 'unlabelled'}': {target.size} of "
                f"{len(request.failures)} failures this round, mean peak loss "
                f"{target.mean_peak_loss:.4f}{severity}, centroid descriptor [{centroid}]")

    def failure_analyses(self, request: PrescriptionRequest) -> str:
        lines = []
        for f in request.context:
            label = self.labels.get(f.episode_id)
            config = ",".join(f"{v:g}" for v in f.start_config)
            lines.append(
                f"\n  - ep{f.episode_id}: config=[{config}] progress={f.t_star}/{f.episode_length} "
                f"peak_loss={f.peak_loss:.4f} root_cause={label.root_cause if label else 'unknown'} "
                f"phase={label.phase if label else 'unknown'}\n"
                f"      {self.geometry(f)}\n"
                f"      VLM: {self.reports.get(f.episode_id, 'none')}")
        return "".join(lines)

    def prescribe(self, request: PrescriptionRequest, feedback: Sequence[Rejection]) -> Proposal:
        self.analyse(request)
        md = self.task.store.metadata
        user = prompts.prescription_user(
            md.description, self.kag_text, self.cluster_summary(request),
            self.failure_analyses(request), feedback_text(feedback), request.bridging_allowed,
            list(md.config_fields))
        ids = [f.episode_id for f in request.context]
        record = CallRecord("prescription", self.cfg.pm_model, prompts.PRESCRIPTION_SYSTEM, user,
                            ids, attempt=len(feedback) + 1)
        self.transcript.append(record)
        constraint = decision_constraint(ids, request.bridging_allowed, request.config_length,
                                         integer_config=md.config_kind == "grid_layout")
        structured = Structured(regex=constraint.regex, grammar=constraint.grammar)
        try:
            text = self.client.complete(record, self.cfg.max_tokens_prescription, (), structured)
            parsed = parse_prescription(text)
        except (ModelError, ReplyError) as err:
            record.ok, record.error = False, record.error or str(err)
            raise ProposalError(str(err)) from None
        record.parsed = parsed.decision_line + " | " + parsed.confidence_line
        return parsed.proposal


def mode_name(mode: FailureMode, failures: list[Failure]) -> str | None:
    """The majority root-cause label of a mode's labelled members (core.partition's rule)."""
    return majority_label([failures[i].root_cause for i in mode.members])


def feedback_text(feedback: Sequence[Rejection]) -> str:
    if not feedback:
        return "none (first attempt)"
    return " ".join(f"Attempt {r.attempt} was rejected ({r.check}): {r.reason}." for r in feedback)


class LanguageModelPrescriber:
    """The prescription model writes the request (full DISEIL)."""

    name = "language_model"

    def __init__(self, stack: ReasoningStack) -> None:
        self.stack = stack

    def propose(self, request: PrescriptionRequest, feedback: Sequence[Rejection]) -> Proposal:
        return self.stack.prescribe(request, feedback)


class LabellingRepresentativePrescriber(RepresentativePrescriber):
    """A4: the deterministic rule prescribes; the stack still perceives and labels."""

    def __init__(self, stack: ReasoningStack) -> None:
        self.stack = stack

    def propose(self, request: PrescriptionRequest, feedback: Sequence[Rejection]) -> Proposal:
        self.stack.analyse(request)
        return super().propose(request, feedback)


def make_reasoning_prescriber(task: Task[Any], prescribe_cfg: PrescribeConfig,
                              reasoning_cfg: ReasoningConfig,
                              client: ModelClient | None = None) -> tuple[Prescriber, ReasoningStack]:
    stack = ReasoningStack(task, reasoning_cfg, client)
    if prescribe_cfg.prescriber == "language_model":
        return LanguageModelPrescriber(stack), stack
    return LabellingRepresentativePrescriber(stack), stack


