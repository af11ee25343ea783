"""failure_monitor: the flag rule and the descriptors.

Listens to the screening rollouts (privileged state per step, per-step loss, episode
ends) and, when asked for a finished rollout, flags each failed episode (eq:flag) and
describes it at t* (eq:desc), publishing one FailureRecord per failure.
"""
from __future__ import annotations

import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
from rclpy.node import Node

from diseil_ros.acquisition.perceive import perceive
from diseil_ros.msg import EpisodeEvents, FailureRecord, ObservationBatch, StepLossBatch
from diseil_ros.nodes import topics, validate
from diseil_ros.recording.encode import failure_msg
from diseil_ros.recording.decode import rows, unpack_actions
from diseil_ros.nodes.workarounds.direct import DirectReader
from diseil_ros.nodes.params import declare_run_config
from diseil_ros.nodes.services import serve
from diseil_ros.nodes.lifecycle import shutting_down, spin
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.acquisition.rollout import Episode
from diseil_ros.srv import GetFailures
from diseil_ros.tasks import make_task

# A rollout the monitor has heard nothing of this long after a GetFailures names it is
# unknown: its episode-start events go out when it begins, long before its Rollout call
# returns, so only a stream lagging by seconds could still bring them.
UNKNOWN_ROLLOUT_GRACE_S = 5.0


@dataclass
class EpisodeTrace:
    config: np.ndarray | None = None
    losses: dict[int, float] = field(default_factory=dict)
    actions: dict[int, np.ndarray] = field(default_factory=dict)
    anchors: dict[int, np.ndarray] = field(default_factory=dict)
    final_state: np.ndarray | None = None
    ended: bool = False
    success: bool = False
    length: int = 0

    def complete(self) -> bool:
        return (self.ended and self.config is not None and len(self.losses) == self.length
                and len(self.anchors) == self.length)


class FailureMonitor(Node):
    def __init__(self) -> None:
        super().__init__("failure_monitor")
        cfg = declare_run_config(self, ["task"])
        self.task = make_task(cfg.task)
        self.lock = threading.Lock()
        self.traces: dict[int, dict[int, EpisodeTrace]] = defaultdict(lambda: defaultdict(EpisodeTrace))
        self.ignored: set[int] = set()
        streams = DirectReader(self.context, "streams", under=self)
        streams.subscribe(ObservationBatch, topics.SCREENING_OBSERVATIONS, STREAM_QOS,
                          self._on_obs)
        streams.subscribe(StepLossBatch, topics.STEP_LOSS, STREAM_QOS, self._on_loss)
        streams.subscribe(EpisodeEvents, topics.EPISODE_EVENTS, STREAM_QOS, self._on_events)
        self.readers = [streams]
        self.failure_pub = self.create_publisher(FailureRecord, "diseil/failures", 100)
        serve(self, GetFailures, topics.GET_FAILURES, self._get)

    def _ignore(self, rollout_id: int) -> None:
        """Losses can arrive before the rollout's purpose is known; drop them once it is."""
        self.ignored.add(rollout_id)
        self.traces.pop(rollout_id, None)

    def _on_obs(self, msg: ObservationBatch) -> None:
        if msg.purpose != topics.MONITORED_PURPOSE or msg.controller != topics.POLICY:
            with self.lock:
                self._ignore(msg.rollout_id)
            return
        anchors = rows(msg.privileged, msg.privileged_dim)
        if len(anchors) != len(msg.episode_ids):
            raise ValueError(f"step {msg.step} of rollout {msg.rollout_id}: {len(anchors)} "
                             f"privileged states for {len(msg.episode_ids)} episodes")
        with self.lock:
            for i, episode_id in enumerate(msg.episode_ids):
                self.traces[msg.rollout_id][episode_id].anchors[msg.step] = anchors[i]

    def _on_loss(self, msg: StepLossBatch) -> None:
        if len(msg.losses) != len(msg.episode_ids) or (
                msg.action_dim and len(msg.actions) != msg.action_dim * len(msg.episode_ids)):
            raise ValueError(f"step {msg.step} of rollout {msg.rollout_id}: {len(msg.losses)} "
                             f"losses and {len(msg.actions)} action values for "
                             f"{len(msg.episode_ids)} episodes")
        with self.lock:
            if msg.rollout_id in self.ignored:
                return
            actions = unpack_actions(msg.actions, msg.action_dim) if msg.action_dim else None
            for i, (episode_id, loss) in enumerate(zip(msg.episode_ids, msg.losses)):
                trace = self.traces[msg.rollout_id][episode_id]
                trace.losses[msg.step] = float(loss)
                if actions is not None:
                    trace.actions[msg.step] = actions[i]

    def _on_events(self, msg: EpisodeEvents) -> None:
        with self.lock:
            if msg.purpose != topics.MONITORED_PURPOSE:
                self._ignore(msg.rollout_id)
                return
            self.ignored.discard(msg.rollout_id)
            n = len(msg.episode_ids)
            configs = rows(msg.configs, msg.config_length)
            ended = msg.event == EpisodeEvents.END
            finals = rows(msg.final_states, msg.state_length) if ended else np.zeros((0, 0))
            if len(configs) != n or (ended and not len(finals) == len(msg.success)
                                     == len(msg.lengths) == n):
                raise ValueError(f"rollout {msg.rollout_id}: the events of {n} episodes do not "
                                 f"carry one configuration (and, at the end, one outcome) each")
            for i, episode_id in enumerate(msg.episode_ids):
                trace = self.traces[msg.rollout_id][episode_id]
                trace.config = configs[i]
                if ended:
                    trace.ended, trace.success = True, bool(msg.success[i])
                    trace.length, trace.final_state = int(msg.lengths[i]), finals[i]

    def _get(self, req: GetFailures.Request, res: GetFailures.Response):
        try:
            timeout = validate.get_failures(req)
        except ValueError as err:
            res.ok, res.message = False, str(err)
            return res
        asked = time.monotonic()
        deadline = asked + timeout
        wanted = list(req.episode_ids)
        while True:
            with self.lock:
                if req.rollout_id in self.ignored:
                    res.ok, res.message = False, (f"rollout {req.rollout_id} is not a watched "
                                                  "policy rollout: it has no failures to flag")
                    return res
                known = req.rollout_id in self.traces
                traces = self.traces.get(req.rollout_id, {})
                missing = [i for i in wanted if i not in traces or not traces[i].complete()]
                if not missing:
                    episodes = [self._episode(i, traces[i]) for i in wanted]
                    self.traces.pop(req.rollout_id, None)
                    break
            if shutting_down(self.context):
                res.ok, res.message = False, "failure_monitor is shutting down"
                return res
            if not known and time.monotonic() > asked + min(timeout, UNKNOWN_ROLLOUT_GRACE_S):
                res.ok, res.message = False, (
                    f"rollout {req.rollout_id} is unknown: nothing of it arrived in "
                    f"{min(timeout, UNKNOWN_ROLLOUT_GRACE_S):.0f} s")
                return res
            if time.monotonic() > deadline:
                res.ok = False
                res.message = (f"rollout {req.rollout_id}: episodes {missing[:10]} incomplete "
                               f"after {timeout:.0f} s (unknown rollout or lost stream)")
                return res
            time.sleep(0.002)
        try:
            failures = perceive(self.task, episodes, req.eta, max(1, req.run_length))
        except ValueError as err:
            res.ok, res.message = False, str(err)
            return res
        res.failures = [failure_msg(f, req.round_index, req.eta) for f in failures]
        self.get_logger().info(f"round {req.round_index}, rollout {req.rollout_id}: "
                               f"{len(failures)} of {len(wanted)} episodes failed and were flagged")
        stamp = self.get_clock().now().to_msg()  # when they were flagged, for the live topic
        for record in res.failures:
            record.header.stamp = stamp
            self.failure_pub.publish(record)
        res.ok = True
        return res

    @staticmethod
    def _episode(episode_id: int, trace: EpisodeTrace) -> Episode:
        steps = range(trace.length)
        assert trace.config is not None  # a complete trace has its configuration
        actions = (np.stack([trace.actions[t] for t in steps]) if len(trace.actions) == trace.length
                   else np.zeros(trace.length, np.int64))  # a policy that sent none
        return Episode(episode_id, trace.config, actions,
                       np.array([trace.losses[t] for t in steps], float),
                       np.stack([trace.anchors[t] for t in steps]), trace.success,
                       trace.final_state)


def main(args: list[str] | None = None) -> None:
    spin(FailureMonitor, args)


if __name__ == "__main__":
    main()
