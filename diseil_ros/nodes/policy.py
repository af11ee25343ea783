"""policy: owns the model and the dataset D.

Answers every ObservationBatch addressed to the policy with an ActionBatch and, on the
rollouts whose failures are watched, the per-step loss of the actions it took
(StepLossBatch); the observations are read on a thread of their own, straight from their
wait set (nodes.direct). Services: fit (add demonstrations, refit from scratch,
recalibrate eta) and trajectory loss (goodness).
"""
from __future__ import annotations

import threading

import numpy as np
from rclpy.node import Node

from diseil_ros.msg import ActionBatch, ObservationBatch, StepLossBatch
from diseil_ros.nodes import topics
from diseil_ros.nodes.direct import DirectReader
from diseil_ros.nodes.convert import f64_field, trajectory, unpack_observations
from diseil_ros.nodes.runtime import declare_run_config, serve, spin, wait_for_subscribers
from diseil_ros.nodes.sim_bridge import STREAM_QOS
from diseil_ros.policies import make_task_policy
from diseil_ros.runner.loop import Dataset, fit_policy
from diseil_ros.srv import Fit, TrajectoryLoss
from diseil_ros.tasks import make_task


# Rollouts of which only the outcome is read: their steps get actions and no per-step loss,
# as in the in-process loop (runner.rollout.run_to_outcome).
OUTCOME_ONLY = frozenset({"heldout", "solvability"})

# How long a screening step's losses wait for the failure monitor to be matched to this
# node's loss publisher (published before that, they would never reach it).
LOSS_READER_TIMEOUT_S = 30.0


class PolicyNode(Node):
    def __init__(self) -> None:
        super().__init__("policy")
        self.cfg = declare_run_config(self, ["task", "obs", "policy.", "diffusion.",
                                             "flag.eta_quantile"])
        task = make_task(self.cfg.task)
        self.policy = make_task_policy(task, self.cfg.obs, self.cfg)
        self.action_width = task.action_width
        self.data = Dataset()
        self.lock = threading.Lock()
        self.action_pub = self.create_publisher(ActionBatch, topics.ACTIONS, STREAM_QOS)
        self.loss_pub = self.create_publisher(StepLossBatch, topics.STEP_LOSS, STREAM_QOS)
        observations = DirectReader(self.context, "policy_observations")
        for topic in (topics.OBSERVATIONS, topics.SCREENING_OBSERVATIONS):
            observations.subscribe(ObservationBatch, topic, STREAM_QOS, self._on_observations)
        self.readers = [observations]
        serve(self, Fit, topics.FIT, self._fit)
        serve(self, TrajectoryLoss, topics.TRAJECTORY_LOSS, self._loss)
        self._answered: set[tuple[int, int]] = set()
        self.get_logger().info(f"policy ready: {type(self.policy).__name__} on {self.cfg.obs}")

    def _on_observations(self, msg: ObservationBatch) -> None:
        if msg.controller != "policy":
            return
        with self.lock:
            if self.policy.net is None:
                self.get_logger().error("observations arrived before the first fit")
                return
            observations = unpack_observations(msg)
            if msg.purpose in OUTCOME_ONLY:
                actions, losses = self.policy.predict(observations), None
            else:
                actions, losses = self.policy.act(observations)
            key = (msg.rollout_id, msg.step)
            # a resent step is answered again but its loss published once
            first_loss = losses is not None and key not in self._answered
            if first_loss:
                self._answered.add(key)
        ids = list(msg.episode_ids)
        self.action_pub.publish(ActionBatch(rollout_id=msg.rollout_id, step=msg.step,
                                            episode_ids=ids, action_dim=self.action_width,
                                            actions=f64_field(actions)))
        if first_loss:
            if msg.purpose == topics.WATCHED and not wait_for_subscribers(
                    self.loss_pub, 1, LOSS_READER_TIMEOUT_S, self.context):
                self.get_logger().error(f"no failure monitor matched to {topics.STEP_LOSS}; "
                                        f"the losses of rollout {msg.rollout_id} are lost")
            self.loss_pub.publish(StepLossBatch(rollout_id=msg.rollout_id, step=msg.step,
                                                episode_ids=ids, losses=f64_field(losses)))

    def _fit(self, req: Fit.Request, res: Fit.Response) -> Fit.Response:
        try:
            demos = [trajectory(d) for d in req.demonstrations]
            with self.lock:
                if req.reset_dataset:
                    self.data = Dataset()
                    self._answered.clear()
                for demo in demos:
                    self.data.add(demo)
                if len(self.data) == 0:
                    raise ValueError("D is empty: send demonstrations with the first fit")
                res.eta, res.fit_seconds = fit_policy(self.policy, self.data, req.seed,
                                                      self.cfg.flag.eta_quantile)
            res.ok = True
            res.dataset_demonstrations = len(self.data)
            res.dataset_samples = int(sum(len(a) for a in self.data.actions))
        except ValueError as err:
            res.ok, res.message = False, str(err)
        return res

    def _loss(self, req: TrajectoryLoss.Request, res: TrajectoryLoss.Response):
        try:
            traj = trajectory(req.trajectory)
            with self.lock:
                losses = self.policy.loss(traj.observations, self.policy.targets(traj.actions))
            res.ok, res.losses, res.mean_loss = True, losses.tolist(), float(np.mean(losses))
        except (ValueError, RuntimeError) as err:
            res.ok, res.message = False, str(err)
        return res


def main(args: list[str] | None = None) -> None:
    spin(PolicyNode, args)


if __name__ == "__main__":
    main()
