"""expert_relay: the expert. A scripted oracle that drives the simulator through the same
lock-step stream the policy uses, or (``expert: teacher``) a teacher at the station, who
drives it through that same stream and answers the requests at the relay's desk
(``nodes.teacher_desk``), so a robot driver or a teleoperating person takes the oracle's
place without the rest of the graph noticing.

Demonstrate: a start (a configuration, or an anchored state for SELECT) -> the expert's
trajectory to the end of the episode, with the steps it controlled, who taught it and the
teacher's seconds. ConsultTeacher (teacher mode): the prescriber's last check of a
proposal, the teacher's accept, decline or edited start. D0, the seed set collected
before the first round, always comes from the scripted oracle.
"""
from __future__ import annotations

import time

from rclpy.node import Node

from diseil_ros.msg import ActionBatch, ObservationBatch
from diseil_ros.nodes import topics, validate
from diseil_ros.recording.encode import f64_field
from diseil_ros.recording.decode import f64, rows
from diseil_ros.nodes.workarounds.direct import DirectReader
from diseil_ros.nodes.services import PeerDied, ServiceTimeout, call, rollout_wait_s, serve
from diseil_ros.nodes.params import CLIENT_PARAMETERS, declare_node_parameters, declare_run_config
from diseil_ros.nodes.lifecycle import companion, spin
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.nodes.teacher_desk import TEACHER_WAIT_S, Answer, TeacherDesk
from diseil_ros.nodes.teacher_key import teacher_key
from diseil_ros.srv import ConsultTeacher, Demonstrate, Rollout
from diseil_ros.tasks import InvalidConfiguration, make_task


class ExpertRelay(Node):
    def __init__(self) -> None:
        super().__init__("expert_relay")
        cfg = declare_run_config(self, ["task", "obs", "expert", "teacher."])
        self.teaching = cfg.expert == "teacher"
        self.task = make_task(cfg.task, cameras=self.teaching)  # a person is shown frames
        self.timeout = declare_node_parameters(self, CLIENT_PARAMETERS)["service_timeout_s"]
        self.io = companion(self, "io")
        self.companions = [self.io]
        self.desk: TeacherDesk | None = None
        self.idle_timeout = cfg.teacher.idle_timeout_s
        if self.teaching:
            self.desk = TeacherDesk(self, self.task, self.idle_timeout, teacher_key())
            self.companions.append(self.desk.node)
            serve(self, ConsultTeacher, topics.TEACHER_CONSULT, self._consult)
        self.accepted: Answer | None = None  # the teacher's answer to the proposal to demonstrate
        self.action_pub = self.io.create_publisher(ActionBatch, self.resolve_topic_name(topics.ACTIONS),
                                                 STREAM_QOS)
        observations = DirectReader(self.context, "observations", under=self)
        observations.subscribe(ObservationBatch, topics.EXPERT_OBSERVATIONS, STREAM_QOS,
                               self._on_observations)
        self.readers = [observations]
        self.rollout = self.io.create_client(Rollout, self.resolve_service_name(topics.ROLLOUT))
        serve(self, Demonstrate, topics.DEMONSTRATE, self._demonstrate)
        self._ids = topics.node_rollout_ids(topics.EXPERT_ROLLOUTS)

    def _on_observations(self, msg: ObservationBatch) -> None:
        if msg.controller == topics.TEACHER and self.desk is not None:
            self.desk.stepped(msg.step)
        if msg.controller != topics.EXPERT:
            return
        try:
            actions = self.task.expert_actions_at(rows(msg.privileged, msg.privileged_dim))
        except (InvalidConfiguration, ValueError) as err:
            self.get_logger().error(f"cannot act on step {msg.step}: {err}")
            return
        self.action_pub.publish(ActionBatch(header=msg.header, rollout_id=msg.rollout_id, step=msg.step,
                                            episode_ids=list(msg.episode_ids),
                                            action_dim=self.task.action_width,
                                            actions=f64_field(actions)))

    def _demonstrate(self, req: Demonstrate.Request, res: Demonstrate.Response):
        """Drive sim_bridge with the expert from the start (or label the given states: one
        step of the batch, no rollout) and return the recorded trajectory."""
        labels = len(req.label_states) > 0
        teacher = self.desk is not None and req.round_index > 0  # D0: the oracle
        rollout = Rollout.Request(rollout_id=next(self._ids), record_trajectory=True,
                                  controller=topics.TEACHER if teacher else topics.EXPERT,
                                  step_timeout_s=self.idle_timeout if teacher else 0.0,
                                  purpose=topics.LABELS if labels else topics.DEMONSTRATION)
        started = time.monotonic()
        try:
            if labels:
                states = rows(req.label_states, req.state_length, ("label_states", "state_length"))
                limit = self.task.expert_step_limit  # STAGGER asks a demonstration's worth
                if len(states) > limit:
                    raise ValueError(f"label_states holds {len(states)} states; at most {limit} "
                                     "(the expert step limit) are labelled in one request")
                rollout.anchor_length, rollout.anchors = states.shape[1], states.ravel().tolist()
                rollout.max_steps = 1
            else:
                rollout.max_steps = req.max_steps
                begin = validate.start(req.start, self.task)
                if begin.anchor_state is not None:
                    anchor = f64(begin.anchor_state)
                    rollout.anchor_length, rollout.anchors = len(anchor), anchor.tolist()
                else:
                    rollout.config_length, rollout.configs = len(begin.config), f64(begin.config).tolist()
            if teacher:
                assert self.desk is not None
                started = self.desk.demonstrating(req.start, rollout.rollout_id)
            wait = TEACHER_WAIT_S if teacher else rollout_wait_s(
                self.timeout, 1, rollout.max_steps or self.task.expert_step_limit)
            out = call(self.rollout, rollout, wait)
        except (ValueError, ServiceTimeout, PeerDied) as err:
            res.ok, res.message = False, str(err)
            return res
        finally:
            if teacher:
                assert self.desk is not None
                self.desk.done()
        res.ok, res.message, res.timed_out = out.ok, out.message, out.timed_out and teacher
        if out.ok:
            demo = res.demonstration = out.trajectory
            demo.round_index = req.round_index
            if labels:  # a label is the expert's answer at that state, whatever follows
                demo.success = True
            demo.teacher_seconds = time.monotonic() - started
            demo.taught_by = "scripted"
            if teacher:
                answer, self.accepted = self.accepted, None
                known = self.desk.last_teacher if self.desk is not None else ""
                demo.taught_by = answer.teacher if answer else (known or "person")
                demo.decision_seconds = answer.decision_seconds if answer else 0.0
            self.get_logger().info(
                f"round {req.round_index}: {'labels' if labels else 'demonstration'} of "
                f"{demo.length} steps by {demo.taught_by}, "
                f"{'succeeded' if demo.success else 'did not succeed'}")
        return res

    def _consult(self, req: ConsultTeacher.Request, res: ConsultTeacher.Response):
        """The teacher's answer to a proposal (blocks until there is one)."""
        assert self.desk is not None
        try:
            validate.consult_request(req, self.task)
        except ValueError as err:
            res.ok, res.message = False, str(err)
            return res
        answer = self.desk.consult(req)
        res.ok, res.verdict, res.reason = True, answer.verdict, answer.reason
        res.teacher, res.decision_seconds = answer.teacher, answer.decision_seconds
        res.refused_edits = list(answer.refused_edits)
        if answer.start is not None:
            res.start = answer.start
        self.accepted = answer if answer.verdict != ConsultTeacher.Response.DECLINE else None
        return res


def main(args: list[str] | None = None) -> None:
    spin(ExpertRelay, args)


if __name__ == "__main__":
    main()
