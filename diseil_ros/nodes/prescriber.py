"""prescriber: owns the constraint store and the prescription loop.

Prescribe: target + context set -> proposal -> checks (the store's V_K, then the
solvability screen, a policy rollout through sim_bridge) -> accepted prescription, or the
fallback after J_max rejections, with every rejected attempt and its reason.
CheckConstraint: V_K of one configuration, for a teacher's tools.
"""
from __future__ import annotations


from rclpy.node import Node

from diseil_ros.acquisition.wiring import make_prescriber, make_verifier, prescription_request
from diseil_ros.acquisition.teacher import (ACCEPT, DECLINE, EDIT, Consult, TeacherAnswer,
                                            verify_with_teacher)
from diseil_ros.core.prescribe import (Candidate, Prescription, PrescriptionRequest, Rejected,
                                       Rejection, Verdict, Verifier, prescribe)
from diseil_ros.nodes import topics, validate
from diseil_ros.recording.encode import prescription_msg, reasoning_call_msg
from diseil_ros.recording.decode import f64
from diseil_ros.nodes.services import PeerDied, ServiceTimeout, call, serve
from diseil_ros.nodes.params import CLIENT_PARAMETERS, declare_node_parameters, declare_run_config
from diseil_ros.nodes.lifecycle import companion, spin
from diseil_ros.nodes.teacher_desk import TEACHER_WAIT_S
from diseil_ros.srv import CheckConstraint, ConsultTeacher, Prescribe, Rollout
from diseil_ros.tasks import make_task


def noting_refusals(verify: Verifier, seen: list[Rejection]) -> Verifier:
    """``verify``, keeping each refusal in ``seen`` (in order, numbered from 1)."""

    def check(candidate: Candidate) -> Verdict:
        verdict = verify(candidate)
        if isinstance(verdict, Rejected):
            seen.append(Rejection(len(seen) + 1, verdict.check, verdict.reason, candidate.kind,
                                  tuple(candidate.cited), teacher=verdict.teacher,
                                  seconds=verdict.seconds))
        return verdict

    return check


class PrescriberNode(Node):
    def __init__(self) -> None:
        super().__init__("prescriber")
        self.cfg = declare_run_config(self, ["task", "prescribe.", "reasoning.", "expert"])
        self.task = make_task(self.cfg.task, cameras=self.cfg.prescribe.uses_models
                              and self.cfg.reasoning.use_vlm)
        self.prescriber, self.stack = make_prescriber(self.cfg, self.task)
        self.verify = make_verifier(self.cfg, self.task, self._solves)
        self.timeout = declare_node_parameters(self, CLIENT_PARAMETERS)["service_timeout_s"]
        self.io = companion(self, "io")
        self.companions = [self.io]
        self.rollout = self.io.create_client(Rollout, self.resolve_service_name(topics.ROLLOUT))
        self.teacher = (self.io.create_client(
            ConsultTeacher, self.resolve_service_name(topics.TEACHER_CONSULT))
                        if self.cfg.expert == "teacher" else None)
        serve(self, Prescribe, topics.PRESCRIBE, self._prescribe)
        serve(self, CheckConstraint, topics.CHECK_CONSTRAINT, self._check)
        self._ids = topics.node_rollout_ids(topics.PRESCRIBER_ROLLOUTS)

    def _solves(self, candidate: Candidate) -> bool:
        """The solvability screen, a policy rollout from the candidate through sim_bridge;
        a start sim_bridge refuses is a ``simulator`` rejection."""
        req = Rollout.Request(rollout_id=next(self._ids), purpose=topics.SOLVABILITY,
                              controller=topics.POLICY)
        if candidate.anchor_state is not None:
            anchor = f64(candidate.anchor_state)
            req.anchor_length, req.anchors = len(anchor), anchor.tolist()
        else:
            req.config_length, req.configs = len(candidate.config), f64(candidate.config).tolist()
        res = call(self.rollout, req, self.timeout)
        if not res.ok:
            raise Rejected("simulator", f"the simulator refused this configuration: {res.message}")
        return bool(res.successes[0])

    def _prescribe(self, req: Prescribe.Request, res: Prescribe.Response):
        try:
            failures = validate.failure_records(req.failures, self.task)
            request = prescription_request(self.cfg, self.task, req.round_index,
                                           validate.mode_set(req.mode_set, failures), failures,
                                           validate.coverage(req, failures))
            if self.stack is not None:
                self.stack.begin_round(req.round_index)
            verify = self.verify
            if self.teacher is not None:
                seen: list[Rejection] = []  # refusals so far this round, shown to the teacher
                verify = noting_refusals(
                    verify_with_teacher(verify, self._consulting(req, request, seen)), seen)
            result = prescribe(self.prescriber, request, verify, self.cfg.prescribe.j_max)
            res.prescription = prescription_msg(result, req.round_index)
            self.get_logger().info(
                f"round {req.round_index}: {result.kind.value} citing {list(result.cited)} after "
                f"{len(result.rejected)} rejected attempt(s)")
            if self.stack is not None:
                res.calls = [reasoning_call_msg(c, req.round_index) for c in self.stack.transcript]
            res.ok = True
        except (ValueError, ServiceTimeout, PeerDied) as err:
            res.ok, res.message = False, str(err)
        return res

    def _consulting(self, req: Prescribe.Request, request: PrescriptionRequest,
                    seen: list[Rejection]) -> Consult:
        """Ask the teacher, through the relay's desk, about this round's candidates."""
        by_id = {m.episode_id: m for m in req.failures}

        def consult(candidate: Candidate, refused: str) -> TeacherAnswer:
            shown = Prescription(candidate.kind, candidate.cited, candidate.start,
                                 self.prescriber.name, list(seen), rationale=candidate.rationale,
                                 target_label=request.target_label,
                                 target_reason=request.target_reason)
            ask = ConsultTeacher.Request(
                round_index=req.round_index, attempt=len(seen) + 1, j_max=self.cfg.prescribe.j_max,
                prescription=prescription_msg(shown, req.round_index),
                target_mode_size=request.target.size,
                target_severity=float(request.target.adjusted_severity
                                      if request.target.adjusted_severity is not None
                                      else request.target.mean_peak_loss),
                context_episode_ids=[f.episode_id for f in request.context],
                cited=[by_id[c] for c in candidate.cited if c in by_id], edit_refused=refused)
            assert self.teacher is not None
            res = call(self.teacher, ask, TEACHER_WAIT_S)
            if not res.ok:
                raise ServiceTimeout(f"the teacher's desk refused the request: {res.message}")
            verdict = {res.ACCEPT: ACCEPT, res.DECLINE: DECLINE, res.EDIT: EDIT}.get(res.verdict)
            if verdict is None:
                raise ValueError(f"the teacher's desk answered verdict {res.verdict}")
            return TeacherAnswer(verdict, res.reason,
                                 validate.start(res.start, self.task) if verdict == EDIT else None,
                                 res.teacher, float(res.decision_seconds),
                                 tuple(str(r) for r in res.refused_edits))

        return consult

    def _check(self, req: CheckConstraint.Request, res: CheckConstraint.Response):
        verdict = self.task.checker.check(list(req.config))
        res.feasible = verdict is None
        if verdict is not None:
            res.check, res.reason = verdict
        return res


def main(args: list[str] | None = None) -> None:
    spin(PrescriberNode, args)


if __name__ == "__main__":
    main()
