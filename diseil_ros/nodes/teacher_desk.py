"""The expert relay's desk for a teacher (``expert: teacher``): the open request, published
latched on /diseil/teacher/request, and the answer service any teacher client calls.

The desk, not a page, holds the state: the request stands until it is answered, a station
that connects or reloads reads it from the latched topic, and only the first answer to a
request is taken (a second page, or a second click, gets ``ok: false``). The consult waits
for the answer as long as it takes, or ``teacher.idle_timeout_s`` when set, after which the
request counts as declined ("timed out").
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from diseil_ros.msg import TeachingRequest
from diseil_ros.nodes import topics, validate
from diseil_ros.nodes.lifecycle import companion
from diseil_ros.nodes.teacher_key import holds_key, key_path
from diseil_ros.reasoning.frames import key_states
from diseil_ros.recording.decode import failure
from diseil_ros.srv import AnswerTeacher
from diseil_ros.tasks.base import Task
from sensor_msgs.msg import Image

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
FRAME_NAMES = ("start", "t*", "end")
STEPS_PERIOD_S = 1.0
TEACHER_WAIT_S = 10 * 86_400.0
"""How long a caller waits on a person (an answer, a demonstration): unbounded in effect;
``teacher.idle_timeout_s`` is what bounds it, at the desk and in sim_bridge."""


@dataclass
class Answer:
    verdict: int  # AnswerTeacher.Request.ACCEPT / DECLINE / EDIT
    reason: str
    start: Any  # Start message (EDIT)
    teacher: str
    decision_seconds: float
    refused_edits: tuple[str, ...] = ()  # edits the desk refused before this answer


def frame_msg(hwc: np.ndarray) -> Image:
    h, w, c = hwc.shape
    return Image(height=h, width=w, encoding="rgb8", is_bigendian=0, step=w * c,
                 data=np.ascontiguousarray(hwc, np.uint8).tobytes())


class TeacherDesk:
    def __init__(self, node: Node, task: Task[Any], idle_timeout_s: float, key: str) -> None:
        self.task, self.idle_timeout, self.key = task, idle_timeout_s, key
        self.node = companion(node, "teacher")  # its own executor
        self.publisher = self.node.create_publisher(
            TeachingRequest, node.resolve_topic_name(topics.TEACHER_REQUEST), LATCHED)
        self.lock = threading.Lock()
        self.answered = threading.Condition(self.lock)
        self.request = TeachingRequest(task=task.name, phase=TeachingRequest.IDLE)
        self.refused_edits: list[str] = []  # of the open request, "check: reason"
        self.shown_at = time.monotonic()
        self.answer: Answer | None = None
        self.last_teacher = ""
        self.steps_sent_at = 0.0
        self.node.create_service(AnswerTeacher, node.resolve_service_name(topics.TEACHER_ANSWER),
                                 self._answer)
        self.publisher.publish(self.request)

    # the request --------------------------------------------------------------------
    def _publish(self) -> None:
        self.request.header.stamp = self.node.get_clock().now().to_msg()
        self.publisher.publish(self.request)

    def consult(self, req: Any) -> Answer:
        """Show a ConsultTeacher request's proposal and wait for the teacher's answer."""
        with self.lock:
            msg = TeachingRequest(
                request_id=self.request.request_id + 1, phase=TeachingRequest.DECIDING,
                task=self.task.name, round_index=req.round_index, attempt=req.attempt,
                j_max=req.j_max, prescription=req.prescription,
                target_mode_size=req.target_mode_size, target_severity=req.target_severity,
                context_episode_ids=list(req.context_episode_ids), edit_refused=req.edit_refused)
            for record in req.cited:
                pictures = self.task.render_frames(np.stack(key_states(self.task, failure(record))))
                msg.frames += [frame_msg(p) for p in pictures]
                msg.frame_captions += [f"ep{record.episode_id} at {name}" for name in FRAME_NAMES]
            if (proposed := self._proposed_start(req.prescription.start)) is not None:
                msg.frames.append(frame_msg(proposed))
                msg.frame_captions.append("the proposed start")
            self.request, self.answer, self.shown_at = msg, None, time.monotonic()
            self.refused_edits = []
            self._publish()
            deadline = None if self.idle_timeout <= 0 else time.monotonic() + self.idle_timeout
            while self.answer is None:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    self.answer = Answer(AnswerTeacher.Request.DECLINE, "timed out", None, "",
                                         self.idle_timeout)
                    break
                self.answered.wait(timeout=0.5 if left is None else min(0.5, left))
            answer = replace(self.answer, refused_edits=tuple(self.refused_edits))
            self.request.phase = TeachingRequest.IDLE
            self._publish()
            return answer

    def _proposed_start(self, start: Any) -> np.ndarray | None:
        """The proposal's start as a picture, whatever its kind: the anchored state of a
        SELECT, the reset of a BRIDGE's (or an edited) configuration; None if it cannot be
        drawn (the teacher still sees its numbers)."""
        try:
            if start.from_anchor:
                state = np.asarray(start.anchor_state, float)
            else:
                config = np.asarray(start.config, float)[None, :]
                state = self.task.anchor(self.task.reset(config))[0]
            picture: np.ndarray = self.task.render_frames(state[None, :])[0]
            return picture
        except Exception:  # noqa: BLE001 - a picture that fails must not lose the request
            return None

    def demonstrating(self, start: Any, rollout_id: int) -> float:
        """The accepted request becomes a demonstration; when it was first shown."""
        with self.lock:
            if self.request.phase != TeachingRequest.IDLE or not self.request.request_id:
                self.request = TeachingRequest(request_id=self.request.request_id + 1,
                                               task=self.task.name)
                self.shown_at = time.monotonic()
            self.request.phase = TeachingRequest.DEMONSTRATING
            self.request.prescription.start = start
            self.request.rollout_id, self.request.steps = rollout_id, 0
            self._publish()
            return self.shown_at

    def stepped(self, steps: int) -> None:
        """A demonstration's step count, republished once a second at most: the request
        carries the cited failures' frames, too heavy to send at the control rate."""
        with self.lock:
            if self.request.phase == TeachingRequest.DEMONSTRATING:
                self.request.steps = steps
                if time.monotonic() - self.steps_sent_at >= STEPS_PERIOD_S:
                    self.steps_sent_at = time.monotonic()
                    self._publish()

    def done(self) -> None:
        with self.lock:
            self.request.phase = TeachingRequest.IDLE
            self._publish()

    # the answer service ---------------------------------------------------------------
    def _answer(self, req: AnswerTeacher.Request, res: AnswerTeacher.Response):
        if not holds_key(req.credential, self.key):
            res.ok, res.message = False, (
                f"this answer does not carry the station's credential (the key in {key_path()}); "
                "only the teacher's station or a client of theirs holding it may answer")
            return res
        with self.lock:
            if self.request.phase != TeachingRequest.DECIDING or req.request_id != self.request.request_id:
                res.ok, res.message = False, (f"request {req.request_id} is not open (the open one "
                                              f"is {self.request.request_id}, phase "
                                              f"{self.request.phase}); it was answered already")
                return res
            if req.answer not in (req.ACCEPT, req.DECLINE, req.EDIT):
                res.ok, res.message = False, f"answer must be ACCEPT, DECLINE or EDIT, not {req.answer}"
                return res
            try:
                validate.teacher_reason(req.reason)
                if req.teacher:
                    validate.teacher_name(req.teacher)
            except ValueError as err:
                res.ok, res.message = False, str(err)
                return res
            if req.answer == req.EDIT:
                try:
                    validate.start(req.start, self.task)
                except ValueError as err:
                    res.ok, res.message = False, f"the edited start is refused: {err}"
                    self.refused_edits.append(f"start: {err}")
                    return res
            self.last_teacher = req.teacher or "person"
            self.answer = Answer(req.answer, req.reason, req.start, self.last_teacher,
                                 time.monotonic() - self.shown_at)
            self.answered.notify_all()
            res.ok = True
            return res
