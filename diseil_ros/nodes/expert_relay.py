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
from diseil_ros.nodes import topics
from diseil_ros.nodes.convert import f64, f64_field, rows
from diseil_ros.nodes.direct import DirectReader
from diseil_ros.nodes.runtime import (PeerDied, ServiceTimeout, call, declare_run_config, serve,
                                      spin)
from diseil_ros.nodes.sim_bridge import STREAM_QOS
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
        if msg.controller != "expert":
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
        rollout = Rollout.Request(rollout_id=next(self._ids), purpose="demonstration",
                                  controller="expert", record_trajectory=True)
        if req.from_anchor:
            rollout.anchor_length, rollout.anchors = len(req.anchor_state), f64(req.anchor_state).tolist()
        else:
            rollout.config_length, rollout.configs = len(req.config), f64(req.config).tolist()
        try:
            out = call(self.rollout, rollout, self.timeout)
        except (ServiceTimeout, PeerDied) as err:
            res.ok, res.message = False, str(err)
            return res
        res.ok, res.message = out.ok, out.message
        if out.ok:
            res.demonstration = out.trajectory
            res.demonstration.round_index = req.round_index
        return res


def main(args: list[str] | None = None) -> None:
    spin(ExpertRelay, args)


if __name__ == "__main__":
    main()
