"""expert_relay: the expert. Here a scripted oracle that drives the simulator through the
same lock-step stream the policy uses, so a robot driver or a teleoperating teacher can
take its place without the rest of the graph noticing.

Demonstrate: a start (a configuration, or an anchored state for SELECT) -> the expert's
trajectory to the end of the episode, with the steps it controlled.
"""
from __future__ import annotations

import itertools

from rclpy.node import Node

from diseil_ros.msg import ActionBatch, ObservationBatch
from diseil_ros.nodes import topics, validate
from diseil_ros.nodes.convert import f64_field
from diseil_ros.recording.decode import f64, rows
from diseil_ros.nodes.workarounds.direct import DirectReader
from diseil_ros.nodes.services import PeerDied, ServiceTimeout, call, serve
from diseil_ros.nodes.params import declare_run_config
from diseil_ros.nodes.lifecycle import spin
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.srv import Demonstrate, Rollout
from diseil_ros.tasks import InvalidConfiguration, make_task


class ExpertRelay(Node):
    def __init__(self) -> None:
        super().__init__("expert_relay")
        cfg = declare_run_config(self, ["task"])
        self.task = make_task(cfg.task)
        self.timeout = self.declare_parameter("service_timeout_s", 60.0).value
        self.io = Node("expert_relay_io")
        self.companions = [self.io]
        self.action_pub = self.io.create_publisher(ActionBatch, topics.ACTIONS, STREAM_QOS)
        observations = DirectReader(self.context, "expert_relay_observations")
        observations.subscribe(ObservationBatch, topics.EXPERT_OBSERVATIONS, STREAM_QOS,
                               self._on_observations)
        self.readers = [observations]
        self.rollout = self.io.create_client(Rollout, topics.ROLLOUT)
        serve(self, Demonstrate, topics.DEMONSTRATE, self._demonstrate)
        self._ids = itertools.count(topics.EXPERT_ROLLOUTS)

    def _on_observations(self, msg: ObservationBatch) -> None:
        if msg.controller != topics.EXPERT:
            return
        try:
            actions = self.task.expert_actions_at(rows(msg.privileged, msg.privileged_dim))
        except (InvalidConfiguration, ValueError) as err:
            self.get_logger().error(f"cannot act on step {msg.step}: {err}")
            return
        self.action_pub.publish(ActionBatch(rollout_id=msg.rollout_id, step=msg.step,
                                            episode_ids=list(msg.episode_ids),
                                            action_dim=self.task.action_width,
                                            actions=f64_field(actions)))

    def _demonstrate(self, req: Demonstrate.Request, res: Demonstrate.Response):
        """Drive sim_bridge with the expert from the start (or label the given states: one
        step of the batch, no rollout) and return the recorded trajectory."""
        labels = len(req.label_states) > 0
        rollout = Rollout.Request(rollout_id=next(self._ids), controller=topics.EXPERT,
                                  record_trajectory=True,
                                  purpose=topics.LABELS if labels else topics.DEMONSTRATION)
        try:
            if labels:
                states = rows(req.label_states, req.state_length)
                rollout.anchor_length, rollout.anchors = states.shape[1], states.ravel().tolist()
                rollout.max_steps = 1
            else:
                begin = validate.start(req.start, self.task)
                if begin.anchor_state is not None:
                    anchor = f64(begin.anchor_state)
                    rollout.anchor_length, rollout.anchors = len(anchor), anchor.tolist()
                else:
                    rollout.config_length, rollout.configs = len(begin.config), f64(begin.config).tolist()
            out = call(self.rollout, rollout, self.timeout)
        except (ValueError, ServiceTimeout, PeerDied) as err:
            res.ok, res.message = False, str(err)
            return res
        res.ok, res.message = out.ok, out.message
        if out.ok:
            res.demonstration = out.trajectory
            res.demonstration.round_index = req.round_index
            if labels:  # a label is the expert's answer at that state, whatever follows
                res.demonstration.success = True
        return res


def main(args: list[str] | None = None) -> None:
    spin(ExpertRelay, args)


if __name__ == "__main__":
    main()
