"""scripted_teacher: a teacher client that uses nothing but the station's ROS interface, and
answers with the task's scripted oracle (GridWorld's BFS expert): it reads each request
from the latched /diseil/teacher/request, accepts it (declining the first
``decline_first`` with a reason), and drives each demonstration step by step on the expert
stream, as a person at the station, a teleop rig or a policy served elsewhere would.

    scripted_teacher --ros-args --params-file DIR/params.yaml -p decline_first:=1
    scripted_teacher --ros-args -p task:=gridworld -p "edits:='0,0,4,4,0,1,1,0,3,3;proposal'"
"""
from __future__ import annotations

import threading

from rclpy.node import Node

from diseil_ros.msg import ActionBatch, ObservationBatch, Start as StartMsg, TeachingRequest
from diseil_ros.nodes import topics
from diseil_ros.recording.encode import f64_field
from diseil_ros.nodes.lifecycle import companion, spin
from diseil_ros.nodes.params import (SCRIPTED_TEACHER_PARAMETERS, declare_node_parameters,
                                     declare_run_config)
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.nodes.services import PeerDied, ServiceTimeout, call
from diseil_ros.nodes.teacher_desk import LATCHED
from diseil_ros.nodes.teacher_key import teacher_key
from diseil_ros.recording.decode import rows
from diseil_ros.srv import AnswerTeacher
from diseil_ros.tasks import make_task


class ScriptedTeacher(Node):
    def __init__(self) -> None:
        super().__init__("scripted_teacher")
        cfg = declare_run_config(self, ["task"])
        self.task = make_task(cfg.task)
        own = declare_node_parameters(self, SCRIPTED_TEACHER_PARAMETERS)
        self.decline_first = own["decline_first"]
        # edited starts to answer the first proposals with, one after another, ";"-separated:
        # a configuration, or "proposal" for the proposal's own configuration from a reset
        self.edits = [e.strip() for e in own["edits"].split(";") if e.strip()]
        self.refusals: list[str] = []  # edit_refused of the requests seen, for the log
        self.name = own["teacher_name"]
        self.key = teacher_key()  # the station's credential: this user's teacher.key
        self.io = companion(self, "io")
        self.companions = [self.io]
        self.answer = self.io.create_client(AnswerTeacher,
                                            self.resolve_service_name(topics.TEACHER_ANSWER))
        self.actions = self.io.create_publisher(ActionBatch, self.resolve_topic_name(topics.ACTIONS),
                                              STREAM_QOS)
        self.answered: set[int] = set()
        self.declined = 0
        self.create_subscription(TeachingRequest, topics.TEACHER_REQUEST, self._on_request, LATCHED)
        self.create_subscription(ObservationBatch, topics.EXPERT_OBSERVATIONS, self._on_step,
                                 STREAM_QOS)

    def _on_request(self, msg: TeachingRequest) -> None:
        if msg.phase != TeachingRequest.DECIDING or msg.request_id in self.answered:
            return
        self.answered.add(msg.request_id)
        self._respond(msg)

    def _respond(self, msg: TeachingRequest) -> None:
        if msg.edit_refused:
            self.refusals.append(msg.edit_refused)
            self.get_logger().info(f"edit refused: {msg.edit_refused}")
        if self.edits:
            edit = self.edits.pop(0)
            config = (list(msg.prescription.start.config) if edit == "proposal"
                      else [float(v) for v in edit.split(",")])
            req = AnswerTeacher.Request(request_id=msg.request_id, teacher=self.name,
                                        answer=AnswerTeacher.Request.EDIT,
                                        start=StartMsg(config=config))
            threading.Thread(target=self._send, args=(req, msg), daemon=True).start()
            return
        decline = self.declined < self.decline_first
        self.declined += decline
        req = AnswerTeacher.Request(
            request_id=msg.request_id, teacher=self.name,
            answer=AnswerTeacher.Request.DECLINE if decline else AnswerTeacher.Request.ACCEPT,
            reason=f"{self.name} declines proposal {msg.request_id} (a scripted decline)"
            if decline else "")
        threading.Thread(target=self._send, args=(req, msg), daemon=True).start()

    def _send(self, req: AnswerTeacher.Request, msg: TeachingRequest) -> None:
        req.credential = self.key
        try:
            res = call(self.answer, req, 60.0)
        except (ServiceTimeout, PeerDied) as err:
            self.get_logger().error(f"answer to request {req.request_id} failed: {err}")
            return
        if not res.ok:  # the request stays open (an edited start the desk refused): go on
            self.get_logger().warning(f"answer to request {req.request_id} refused: {res.message}")
            if req.answer == AnswerTeacher.Request.EDIT:
                self._respond(msg)

    def _on_step(self, msg: ObservationBatch) -> None:
        if msg.controller != topics.TEACHER:
            return
        actions = self.task.expert_actions_at(rows(msg.privileged, msg.privileged_dim))
        self.actions.publish(ActionBatch(header=msg.header, rollout_id=msg.rollout_id, step=msg.step,
                                         episode_ids=list(msg.episode_ids),
                                         action_dim=self.task.action_width,
                                         actions=f64_field(actions)))


def main(args: list[str] | None = None) -> None:
    spin(ScriptedTeacher, args)


if __name__ == "__main__":
    main()
