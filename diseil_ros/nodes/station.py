"""station: the ROS side of the teacher station (``diseil teach``).

It reads what the graph publishes (the relay's latched request, the teacher-controlled
steps of the expert stream, the demonstrations, evaluations and round reports), keeps the
page's view of it, and sends what the person does: answers to the relay's desk, and one
action per step on /diseil/actions. The graph holds the state; a page that reloads gets
the view again, and a key for a step that has its action already is ignored.

GridWorld takes one step per key press. A robot task is teleoperated (station.teleop):
while the person holds keys, a driver thread answers each step at the control rate with
the action the keys make, so the picture moves as the robot does.
"""
from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
from rclpy.node import Node

from diseil_ros.msg import (ActionBatch, Demonstration, EpisodeEvents, Evaluation,
                            ObservationBatch, RoundReport, Start as StartMsg, TeachingRequest)
from diseil_ros.nodes import topics
from diseil_ros.recording.encode import f64_field
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.nodes.services import PeerDied, ServiceTimeout, call
from diseil_ros.nodes.teacher_desk import LATCHED
from diseil_ros.nodes.teacher_key import teacher_key
from diseil_ros.recording.decode import image_hwc, rows
from diseil_ros.srv import AnswerTeacher
from diseil_ros.station.pictures import png_uri
from diseil_ros.station.run_state import DeskWatch, run_state
from diseil_ros.station.teleop import (CONTROLS as ROBOT_CONTROLS, GRIPPER_KEY, POINTER_CONTROLS,
                                      PointerTeleop, Teleop)
from diseil_ros.station.teleop import GRID_CONTROLS, grid_action
from diseil_ros.tasks import InvalidConfiguration, make_task
from diseil_ros.tasks.robot import RobosuiteTask

PHASES = {TeachingRequest.IDLE: "idle", TeachingRequest.DECIDING: "deciding",
          TeachingRequest.DEMONSTRATING: "demonstrating"}
CONTROL_RATE_HZ = 20.0  # robosuite's control_freq in tasks/robot.py
LIVE_FRAME = 192  # pixels a side of the live robot picture (the page shows it at 320)


def image_uri(msg: Any, shown: int = 160) -> str:
    """A sensor_msgs/Image as a PNG data URI, a small picture upscaled to about ``shown``."""
    return png_uri(image_hwc(msg), max(1, round(shown / max(1, msg.width))))


def editable_start(task: Any, start: Any) -> dict[str, Any]:
    """What the page's edit box starts from: the proposed start as a configuration. For an
    anchored start (a SELECT's t* state) that is the configuration whose reset stands
    where the failure stood at t* (``Task.config_at``), where the task has one; else the
    episode's start configuration, and the page says so."""
    config = [float(v) for v in start.config]
    if start.from_anchor and task is not None:
        try:
            at = task.config_at(np.asarray(start.anchor_state, float))
        except (InvalidConfiguration, ValueError):
            at = None
        if at is not None:
            return {"start": [float(v) for v in at], "start_is": "the t* state"}
        return {"start": config, "start_is": "the failed episode's start (its t* state is "
                                             "not a configuration of this task)"}
    return {"start": config, "start_is": "the proposed start"}


class Station:
    def __init__(self, node: Node, teacher: str = "person",
                 rate_hz: float = CONTROL_RATE_HZ) -> None:
        self.node, self.teacher, self.period = node, teacher, 1.0 / rate_hz
        self.lock = threading.Lock()
        self.stepped = threading.Condition(self.lock)  # a step waits, or the keys changed
        self.task: Any = None
        self.teleop: Teleop | PointerTeleop | None = None  # continuous-action tasks
        self.closed = False
        self.push: Any = lambda message: None  # set by the web side: send to every page
        self.request: dict[str, Any] = {"phase": "idle", "request_id": 0}
        self.step: dict[str, Any] | None = None  # the teacher-controlled step waiting for an action
        self.sent: tuple[int, int] | None = None  # the step an action was sent for, and when
        self.sent_at = 0.0
        self.driven: dict[int, int] = {}  # rollout -> actions this station sent for it
        self.to_render: list[Any] | None = None  # robot: the latest step's privileged state
        self.request_frames: tuple[int, list[dict[str, str]]] = (-1, [])
        self.frame = ""
        self.history: list[dict[str, Any]] = []
        self.status: dict[str, Any] = {}
        self.curve: dict[int, float] = {}
        self.desk = DeskWatch()  # the run's relay desk, by its request publisher
        self.run = run_state(self.desk, time.monotonic(), {})
        self.key = teacher_key()  # every answer carries it: the relay takes no other
        self.answer = node.create_client(AnswerTeacher,
                                         node.resolve_service_name(topics.TEACHER_ANSWER))
        self.actions = node.create_publisher(ActionBatch, topics.ACTIONS, STREAM_QOS)
        node.create_subscription(TeachingRequest, topics.TEACHER_REQUEST, self._on_request, LATCHED)
        node.create_subscription(ObservationBatch, topics.EXPERT_OBSERVATIONS, self._on_step,
                                 STREAM_QOS)
        node.create_subscription(EpisodeEvents, topics.EPISODE_EVENTS, self._on_events, STREAM_QOS)
        node.create_subscription(Demonstration, "diseil/demonstration", self._on_demo, 10)
        node.create_subscription(Evaluation, "diseil/evaluation", self._on_evaluation, 10)
        node.create_subscription(RoundReport, "diseil/round_report", self._on_report, LATCHED)
        for target, name in ((self._drive, "teleop"), (self._render, "render"),
                             (self._watch_run, "run")):
            threading.Thread(target=target, name=name, daemon=True).start()

    def close(self) -> None:
        with self.lock:
            self.closed = True
            self.stepped.notify_all()

    # what the page sees ---------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        with self.lock:
            return {"request": self.request, "step": self.step, "frame": self.frame,
                    "history": self.history, "status": self.status, "run": self.run,
                    "curve": [self.curve[k] for k in sorted(self.curve)],
                    "driven": {str(k): v for k, v in self.driven.items()}, **self._controls()}

    def _controls(self) -> dict[str, Any]:
        """How the person drives this task (known from the first request on)."""
        pointer = isinstance(self.teleop, PointerTeleop)
        return {"controls": POINTER_CONTROLS if pointer else ROBOT_CONTROLS if self.teleop else GRID_CONTROLS,
                "continuous": self.teleop is not None, "pointer": pointer,
                "gripper": "closed" if self.teleop and self.teleop.gripper_closed else "open"}

    def _update(self, **parts: Any) -> None:
        self.push({"type": "update", **parts})

    def _on_request(self, msg: TeachingRequest) -> None:
        if self.task is None and msg.task:
            task = make_task(msg.task, cameras=True)
            if isinstance(task, RobosuiteTask):
                task.simplify_for_live_view()
            with self.lock:
                self.task = task
                if task.action_kind == "continuous":
                    self.teleop = (PointerTeleop(task.action_width) if task.teleop_kind == "pointer"
                                   else Teleop(task.action_width))
        p = msg.prescription
        request = {
            "request_id": msg.request_id, "phase": PHASES.get(msg.phase, str(msg.phase)),
            "round": msg.round_index, "attempt": msg.attempt, "j_max": msg.j_max,
            "kind": p.kind, "cited": list(p.cited_episode_ids),
            **editable_start(self.task, p.start),
            "from_anchor": bool(p.start.from_anchor), "anchor_step": p.start.anchor_step,
            "rationale": p.rationale, "target_reason": p.target_reason,
            "confidence": p.confidence, "label": p.target_label,
            "rejected": [{"attempt": r.attempt, "check": r.check, "reason": r.reason}
                         for r in p.rejected],
            "target_size": msg.target_mode_size, "target_severity": msg.target_severity,
            "context": list(msg.context_episode_ids), "edit_refused": msg.edit_refused,
            "steps": msg.steps,
            "stamp_ms": msg.header.stamp.sec * 1000 + msg.header.stamp.nanosec / 1e6,
            "frames": self._frames_of(msg),
        }
        with self.lock:
            if request["phase"] == "demonstrating" and self.request.get("phase") != "demonstrating" \
                    and self.teleop is not None:
                self.teleop.new_demonstration()
            self.request = request
            if request["phase"] != "demonstrating":
                self.step = None
        self._update(request=request, **self._controls())

    def _frames_of(self, msg: TeachingRequest) -> list[dict[str, str]]:
        """The cited failures' pictures, encoded once per request (it is republished with
        every change of phase and step count)."""
        if self.request_frames[0] != msg.request_id:
            self.request_frames = (msg.request_id, [
                {"caption": c, "src": image_uri(f)} for c, f in zip(msg.frame_captions, msg.frames)])
        return self.request_frames[1]

    def _on_step(self, msg: ObservationBatch) -> None:
        if msg.controller != topics.TEACHER or self.task is None:
            return
        privileged = rows(msg.privileged, msg.privileged_dim)
        with self.lock:
            if self.sent == (msg.rollout_id, msg.step) and time.monotonic() - self.sent_at < 3.0:
                return  # a step resent while its action is on the way (a lost one: ask again)
            task, robot = self.task, self.teleop is not None
        step = {"rollout_id": msg.rollout_id, "step": msg.step,
                "episode_ids": list(msg.episode_ids), "privileged": privileged[0].tolist(),
                "shown_at": time.time()}
        if robot:  # the driver answers at once; the picture follows on the render thread
            with self.lock:
                self.step, self.to_render = step, step["privileged"]
                self.stepped.notify_all()
            self._update(step=step)
            return
        uri = png_uri(task.render_frames(privileged[:1])[0], 2)
        with self.lock:
            self.step, self.frame = step, uri
        self._update(step=step, frame=uri)

    def _on_events(self, msg: EpisodeEvents) -> None:
        """The end of a demonstration this station drove: its last picture is the state
        after the last step (the steps show each state before its action)."""
        with self.lock:
            task, robot, ours = self.task, self.teleop is not None, msg.rollout_id in self.driven
        if msg.event != EpisodeEvents.END or not ours or task is None or not msg.state_length:
            return
        final = rows(msg.final_states, msg.state_length)[:1]
        if robot:
            with self.lock:
                self.to_render = final[0].tolist()
                self.stepped.notify_all()
            return
        uri = png_uri(task.render_frames(final)[0], 2)
        with self.lock:
            self.frame = uri
        self._update(frame=uri)

    def _render(self) -> None:
        """A robot's live picture: the latest step's state, rendered as fast as the CPU
        allows (a step that arrives meanwhile replaces the one waiting)."""
        while True:
            with self.lock:
                while not self.closed and self.to_render is None:
                    self.stepped.wait(0.5)
                if self.closed:
                    return
                privileged, self.to_render, task = self.to_render, None, self.task
            uri = png_uri(task.render_frames(np.array([privileged]), LIVE_FRAME)[0], jpeg=True)
            with self.lock:
                self.frame = uri
            self._update(frame=uri)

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
                  "unit": (msg.budget_unit or "demonstrations").replace("_", " "),
                  "success_rate": msg.success_rate, "stopped": msg.stop_reason}
        with self.lock:
            self.status = status
        self._update(status=status)

    def _watch_run(self) -> None:
        """Once a second: is the run's desk still there (``station.run_state``)?"""
        topic = self.node.resolve_topic_name(topics.TEACHER_REQUEST)
        while not self.closed:
            try:
                present = self.node.count_publishers(topic) > 0
            except Exception:  # the node is being destroyed as the station closes
                return
            with self.lock:
                now = time.monotonic()
                self.desk.observe(present, now)
                run = run_state(self.desk, now, self.status)
                changed, self.run = run != self.run, run
            if changed:
                self._update(run=run)
            time.sleep(1.0)

    # what the person does -----------------------------------------------------------------
    def handle(self, message: dict[str, Any]) -> dict[str, Any] | None:
        kind = message.get("type")
        if kind == "answer":
            return self._answer(message)
        if kind == "key":
            return self._key(str(message.get("key", "")))
        if kind == "held":
            return self._held(message.get("keys", []))
        if kind == "pointer":
            return self._pointer(message)
        return {"type": "error", "message": f"unknown message type {kind!r}"}

    def _answer(self, message: dict[str, Any]) -> dict[str, Any]:
        answers = {"accept": AnswerTeacher.Request.ACCEPT, "decline": AnswerTeacher.Request.DECLINE,
                   "edit": AnswerTeacher.Request.EDIT}
        if message.get("answer") not in answers:
            return {"type": "answered", "ok": False, "message": "answer accept, decline or edit"}
        req = AnswerTeacher.Request(request_id=int(message.get("request_id", 0)),
                                    answer=answers[message["answer"]], teacher=self.teacher,
                                    credential=self.key,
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
        return {"type": "answered", "ok": bool(res.ok), "message": res.message,
                "answer": message["answer"]}

    def _key(self, key: str) -> dict[str, Any]:
        if self.teleop is not None:
            return self._robot_key(key)
        action = grid_action(key)
        if action is None:
            return {"type": "key", "ok": False, "message": f"{key!r} is not a move: "
                    f"{GRID_CONTROLS}"}
        with self.lock:
            step = self.step
            if step is None:
                return {"type": "key", "ok": False, "message": "no step is waiting for a key"}
            where = self._claim(step)
            if where is None:
                return {"type": "key", "ok": False, "message": "this step has its action already"}
        self._send(where, step["episode_ids"], np.array([float(action)]))
        self._update(step=None)
        return {"type": "key", "ok": True, "step": where[1], "action": action}

    # robot teleoperation ------------------------------------------------------------------
    def _robot_key(self, key: str) -> dict[str, Any]:
        if key != GRIPPER_KEY:  # motion keys arrive as the held set
            return {"type": "key", "ok": True}
        with self.lock:
            assert self.teleop is not None
            if self.request.get("phase") != "demonstrating":
                return {"type": "key", "ok": False, "message": "no demonstration is running"}
            self.teleop.toggle_gripper()
            gripper = "closed" if self.teleop.gripper_closed else "open"
            self.stepped.notify_all()
        self._update(gripper=gripper)
        return {"type": "key", "ok": True, "gripper": gripper}

    def _held(self, keys: Any) -> dict[str, Any]:
        if self.teleop is None:
            return {"type": "held", "ok": False, "message": "this task takes one key per step"}
        if not isinstance(keys, list) or len(keys) > 20:
            return {"type": "held", "ok": False, "message": "held keys are a short list"}
        with self.lock:
            self.teleop.hold([str(k) for k in keys])
            self.stepped.notify_all()
        return {"type": "held", "ok": True}

    def _pointer(self, message: dict[str, Any]) -> dict[str, Any]:
        if not isinstance(self.teleop, PointerTeleop):
            return {"type": "pointer", "ok": False, "message": "this task is not driven by the mouse"}
        try:
            x, y, down = float(message.get("x", -1)), float(message.get("y", -1)), bool(message.get("down"))
            with self.lock:
                self.teleop.point(x, y, down)
                self.stepped.notify_all()
        except (TypeError, ValueError) as err:
            return {"type": "pointer", "ok": False, "message": str(err)}
        return {"type": "pointer", "ok": True}

    def _drive(self) -> None:
        """Answer each waiting step of a robot demonstration with the held keys' action, no
        faster than the control rate, while a key is held."""
        last = 0.0
        while True:
            with self.lock:
                while not self.closed and not (
                        self.teleop is not None and self.step is not None
                        and self.request.get("phase") == "demonstrating" and self.teleop.moving):
                    self.stepped.wait(0.5)
                if self.closed:
                    return
            time.sleep(max(0.0, last + self.period - time.monotonic()))
            with self.lock:
                step, teleop = self.step, self.teleop
                if step is None or teleop is None or not teleop.moving:
                    continue
                where = self._claim(step)
                if where is None:
                    self.step = None
                    continue
                action = teleop.action()
            last = time.monotonic()
            self._send(where, step["episode_ids"], action)

    def _claim(self, step: dict[str, Any]) -> tuple[int, int] | None:
        """(rollout, step) of the waiting ``step``, now taken by this station's action; None
        when it has its action already. Call with the lock held."""
        where = (step["rollout_id"], step["step"])
        if self.sent == where:
            return None
        self.sent, self.sent_at, self.step = where, time.monotonic(), None
        self.driven[where[0]] = self.driven.get(where[0], 0) + 1
        return where

    def _send(self, where: tuple[int, int], episode_ids: list[int], action: np.ndarray) -> None:
        answer = ActionBatch(rollout_id=where[0], step=where[1], episode_ids=episode_ids,
                             action_dim=len(action), actions=f64_field(action))
        answer.header.stamp = self.node.get_clock().now().to_msg()  # when the person acted
        self.actions.publish(answer)
