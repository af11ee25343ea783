"""station: the ROS side of the teacher station (``diseil teach``).

It reads what the graph publishes (the relay's latched request, the teacher-controlled
steps of the expert stream, the demonstrations, evaluations and round reports), keeps the
page's view of it, and sends what the person does: answers to the relay's desk, and one
action per step on /diseil/actions. The graph holds the state; a page that reloads gets
the view again, and a key for a step that has its action already is ignored.
"""
from __future__ import annotations

import base64
import io
import threading
import time
from typing import Any

import numpy as np
from rclpy.node import Node

from diseil_ros.msg import (ActionBatch, Demonstration, Evaluation, ObservationBatch, RoundReport,
                            Start as StartMsg, TeachingRequest)
from diseil_ros.nodes import topics
from diseil_ros.nodes.convert import f64_field
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.nodes.services import PeerDied, ServiceTimeout, call
from diseil_ros.nodes.teacher_desk import LATCHED
from diseil_ros.recording.decode import rows
from diseil_ros.srv import AnswerTeacher
from diseil_ros.tasks import make_task

# GridWorld's actions (tasks/gridworld.py MOVES): up, down, left, right.
GRID_KEYS = {"ArrowUp": 0, "w": 0, "ArrowDown": 1, "s": 1, "ArrowLeft": 2, "a": 2,
             "ArrowRight": 3, "d": 3}
PHASES = {TeachingRequest.IDLE: "idle", TeachingRequest.DECIDING: "deciding",
          TeachingRequest.DEMONSTRATING: "demonstrating"}


def png_uri(hwc: np.ndarray, scale: int = 1) -> str:
    from PIL import Image as PILImage

    picture = PILImage.fromarray(np.ascontiguousarray(hwc, np.uint8))
    if scale > 1:
        picture = picture.resize((picture.width * scale, picture.height * scale),
                                 PILImage.Resampling.NEAREST)
    buffer = io.BytesIO()
    picture.save(buffer, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()


def image_uri(msg: Any, scale: int = 4) -> str:
    return png_uri(np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.width, 3), scale)


class Station:
    def __init__(self, node: Node, teacher: str = "person") -> None:
        self.node, self.teacher = node, teacher
        self.lock = threading.Lock()
        self.task: Any = None
        self.push: Any = lambda message: None  # set by the web side: send to every page
        self.request: dict[str, Any] = {"phase": "idle", "request_id": 0}
        self.step: dict[str, Any] | None = None  # the teacher-controlled step waiting for an action
        self.sent: tuple[int, int] | None = None  # the step an action was sent for, and when
        self.sent_at = 0.0
        self.frame = ""
        self.history: list[dict[str, Any]] = []
        self.status: dict[str, Any] = {}
        self.curve: dict[int, float] = {}
        self.answer = node.create_client(AnswerTeacher, topics.TEACHER_ANSWER)
        self.actions = node.create_publisher(ActionBatch, topics.ACTIONS, STREAM_QOS)
        node.create_subscription(TeachingRequest, topics.TEACHER_REQUEST, self._on_request, LATCHED)
        node.create_subscription(ObservationBatch, topics.EXPERT_OBSERVATIONS, self._on_step,
                                 STREAM_QOS)
        node.create_subscription(Demonstration, "/diseil/demonstration", self._on_demo, 10)
        node.create_subscription(Evaluation, "/diseil/evaluation", self._on_evaluation, 10)
        node.create_subscription(RoundReport, "/diseil/round_report", self._on_report, LATCHED)

    # what the page sees ---------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        with self.lock:
            return {"request": self.request, "step": self.step, "frame": self.frame,
                    "history": self.history, "status": self.status,
                    "curve": [self.curve[k] for k in sorted(self.curve)],
                    "controls": "arrow keys or WASD move the agent one cell"}

    def _update(self, **parts: Any) -> None:
        self.push({"type": "update", **parts})

    def _on_request(self, msg: TeachingRequest) -> None:
        if self.task is None and msg.task:
            self.task = make_task(msg.task)
        p = msg.prescription
        request = {
            "request_id": msg.request_id, "phase": PHASES.get(msg.phase, str(msg.phase)),
            "round": msg.round_index, "attempt": msg.attempt, "j_max": msg.j_max,
            "kind": p.kind, "cited": list(p.cited_episode_ids), "start": list(p.start.config),
            "from_anchor": bool(p.start.from_anchor), "anchor_step": p.start.anchor_step,
            "rationale": p.rationale, "confidence": p.confidence, "label": p.target_label,
            "rejected": [{"attempt": r.attempt, "check": r.check, "reason": r.reason}
                         for r in p.rejected],
            "target_size": msg.target_mode_size, "target_severity": msg.target_severity,
            "context": list(msg.context_episode_ids), "edit_refused": msg.edit_refused,
            "steps": msg.steps,
            "stamp_ms": msg.header.stamp.sec * 1000 + msg.header.stamp.nanosec / 1e6,
            "frames": [{"caption": c, "src": image_uri(f)}
                       for c, f in zip(msg.frame_captions, msg.frames)],
        }
        with self.lock:
            self.request = request
            if request["phase"] != "demonstrating":
                self.step = None
        self._update(request=request)

    def _on_step(self, msg: ObservationBatch) -> None:
        if msg.controller != topics.TEACHER or self.task is None:
            return
        privileged = rows(msg.privileged, msg.privileged_dim)
        with self.lock:
            if self.sent == (msg.rollout_id, msg.step) and time.monotonic() - self.sent_at < 3.0:
                return  # a step resent while its action is on the way (a lost one: ask again)
            self.step = {"rollout_id": msg.rollout_id, "step": msg.step,
                         "episode_ids": list(msg.episode_ids),
                         "privileged": privileged[0].tolist(), "shown_at": time.time()}
            self.frame = png_uri(self.task.render_frames(privileged[:1])[0], 2)
            step = self.step
        self._update(step=step, frame=self.frame)

    def _on_demo(self, msg: Demonstration) -> None:
        entry = {"round": msg.round_index, "taught_by": msg.taught_by, "steps": msg.expert_steps,
                 "success": bool(msg.success), "teacher_seconds": round(msg.teacher_seconds, 1),
                 "decision_seconds": round(msg.decision_seconds, 1)}
        with self.lock:
            self.history.append(entry)
            history = list(self.history)
        self._update(history=history)

    def _on_evaluation(self, msg: Evaluation) -> None:
        with self.lock:
            self.curve[msg.round_index] = msg.success_rate
            curve = [self.curve[k] for k in sorted(self.curve)]
        self._update(curve=curve)

    def _on_report(self, msg: RoundReport) -> None:
        status = {"round": msg.round_index, "used": msg.demonstrations_used, "budget": msg.budget,
                  "success_rate": msg.success_rate, "stopped": msg.stop_reason}
        with self.lock:
            self.status = status
        self._update(status=status)

    # what the person does -----------------------------------------------------------------
    def handle(self, message: dict[str, Any]) -> dict[str, Any] | None:
        kind = message.get("type")
        if kind == "answer":
            return self._answer(message)
        if kind == "key":
            return self._key(str(message.get("key", "")))
        return {"type": "error", "message": f"unknown message type {kind!r}"}

    def _answer(self, message: dict[str, Any]) -> dict[str, Any]:
        answers = {"accept": AnswerTeacher.Request.ACCEPT, "decline": AnswerTeacher.Request.DECLINE,
                   "edit": AnswerTeacher.Request.EDIT}
        if message.get("answer") not in answers:
            return {"type": "answered", "ok": False, "message": "answer accept, decline or edit"}
        req = AnswerTeacher.Request(request_id=int(message.get("request_id", 0)),
                                    answer=answers[message["answer"]], teacher=self.teacher,
                                    reason=str(message.get("reason", ""))[:500])
        if message["answer"] == "edit":
            try:
                config = [float(v) for v in message.get("start", [])][:1000]
            except (TypeError, ValueError):
                return {"type": "answered", "ok": False, "message": "a start is a list of numbers"}
            req.start = StartMsg(config=config)
        try:
            res = call(self.answer, req, 30.0)
        except (ServiceTimeout, PeerDied) as err:
            return {"type": "answered", "ok": False, "message": str(err)}
        return {"type": "answered", "ok": bool(res.ok), "message": res.message}

    def _key(self, key: str) -> dict[str, Any]:
        action = GRID_KEYS.get(key)
        with self.lock:
            step = self.step
            if action is None or step is None:
                return {"type": "key", "ok": False, "message": "no step is waiting for this key"}
            where = (step["rollout_id"], step["step"])
            if self.sent == where:
                return {"type": "key", "ok": False, "message": "this step has its action already"}
            self.sent, self.sent_at, self.step = where, time.monotonic(), None
        self.actions.publish(ActionBatch(rollout_id=where[0], step=where[1],
                                         episode_ids=step["episode_ids"], action_dim=1,
                                         actions=f64_field([float(action)])))
        self._update(step=None)
        return {"type": "key", "ok": True, "step": where[1], "action": action}


def run_station(port: int, token: str, host: str = "127.0.0.1", teacher: str = "person") -> None:
    """Serve the station until Ctrl-C (``diseil teach``)."""
    import uvicorn

    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.nodes.workarounds.discovery import ros_environment
    from diseil_ros.station.app import Hub, make_app

    ros_environment()
    with spinning_node("station") as node:
        station = Station(node, teacher)
        hub = Hub(station.snapshot, station.handle)
        station.push = hub.push
        print(f"station: http://{host}:{port}/?token={token}", flush=True)
        uvicorn.Server(uvicorn.Config(make_app(hub, token, port), host=host, port=port,
                                      log_level="warning", ws="websockets-sansio")).run()
