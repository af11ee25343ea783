"""policy: owns the model and the dataset D.

Answers every ObservationBatch addressed to the policy with an ActionBatch and, on the
rollouts whose failures are watched, the per-step loss of the actions it took
(StepLossBatch); the observations are read on a thread of their own, straight from their
wait set (nodes.workarounds.direct). Services: fit (add demonstrations, refit from scratch,
recalibrate eta), trajectory loss (goodness), and the run's watch (a query gate's models
or STAGGER's scoring, ``acquisition.watch``), which reads every step of a watched rollout
here, beside the policy: prepare watch, and watch result once the rollout has ended.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from rclpy.node import Node

from diseil_ros.acquisition.chunks import ChunkExecution, StepActor, actor_for
from diseil_ros.acquisition.dataset import Dataset, fit_policy
from diseil_ros.acquisition.registry import make_watch
from diseil_ros.acquisition.watch import PolicySide
from diseil_ros.config import RunConfig
from diseil_ros.msg import ActionBatch, ObservationBatch, StepLossBatch
from diseil_ros.nodes import topics, validate
from diseil_ros.recording.encode import f64_field
from diseil_ros.recording.decode import rows, unpack_observations
from diseil_ros.nodes.workarounds.direct import DirectReader
from diseil_ros.nodes.params import declare_run_config
from diseil_ros.nodes.services import serve
from diseil_ros.nodes.lifecycle import spin, wait_for_subscribers
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.nodes.topics import OUTCOME_ONLY
from diseil_ros.policies import make_task_policy
from diseil_ros.srv import Fit, PrepareWatch, TrajectoryLoss, WatchResult
from diseil_ros.tasks import make_task

# How long a screening step's losses wait for the failure monitor to be matched to this
# node's loss publisher (published before that, they would never reach it).
LOSS_READER_TIMEOUT_S = 30.0


class PolicyNode(Node):
    def __init__(self) -> None:
        super().__init__("policy")
        self.cfg: RunConfig = declare_run_config(self, ["task", "obs", "method", "seed",
                                                        "d0_size", "policy.", "diffusion.",
                                                        "flag."])
        self.task = make_task(self.cfg.task)
        self.policy = make_task_policy(self.task, self.cfg.obs, self.cfg)
        self.action_width = self.task.action_width
        self.watch = make_watch(self.cfg)
        self.watching: int | None = None  # the watched rollout in progress
        self.data = Dataset()
        self.lock = threading.Lock()
        self._actor: StepActor | ChunkExecution = actor_for(self.policy)
        self._actor_rollout: int | None = None  # the rollout whose chunks _actor holds
        self.action_pub = self.create_publisher(ActionBatch, topics.ACTIONS, STREAM_QOS)
        self.loss_pub = self.create_publisher(StepLossBatch, topics.STEP_LOSS, STREAM_QOS)
        observations = DirectReader(self.context, "observations", under=self)
        for topic in (topics.OBSERVATIONS, topics.SCREENING_OBSERVATIONS):
            observations.subscribe(ObservationBatch, topic, STREAM_QOS, self._on_observations)
        self.readers = [observations]
        serve(self, Fit, topics.FIT, self._fit)
        serve(self, TrajectoryLoss, topics.TRAJECTORY_LOSS, self._loss)
        serve(self, PrepareWatch, topics.PREPARE_WATCH, self._prepare_watch)
        serve(self, WatchResult, topics.WATCH_RESULT, self._watch_result)
        self._answered: set[tuple[int, int]] = set()
        self.get_logger().info(f"policy ready: {type(self.policy).__name__} on {self.cfg.obs}")

    def _on_observations(self, msg: ObservationBatch) -> None:
        if msg.controller != topics.POLICY:
            return
        with self.lock:
            if self.policy.net is None:
                self.get_logger().error("observations arrived before the first fit")
                return
            observations = unpack_observations(msg)
            if msg.rollout_id != self._actor_rollout:  # each rollout executes its own chunks
                self._actor, self._actor_rollout = actor_for(self.policy), msg.rollout_id
            actions, losses = self._actor.step(
                observations, [(msg.rollout_id, e) for e in msg.episode_ids],
                np.full(len(observations), msg.step), msg.purpose not in OUTCOME_ONLY)
            key = (msg.rollout_id, msg.step)
            # a resent step is answered again but its loss published (and watched) once
            first_loss = losses is not None and key not in self._answered
            if first_loss:
                self._answered.add(key)
                if msg.purpose == topics.WATCHED_PURPOSE and losses is not None:
                    self._watch_step(msg, observations, actions, losses)
                    first_loss = False  # nobody reads a watched rollout's losses
        ids = list(msg.episode_ids)
        self.action_pub.publish(ActionBatch(header=msg.header, rollout_id=msg.rollout_id,
                                            step=msg.step, episode_ids=ids,
                                            action_dim=self.action_width,
                                            actions=f64_field(actions)))
        if first_loss:
            if msg.purpose == topics.MONITORED_PURPOSE and not wait_for_subscribers(
                    self.loss_pub, 1, LOSS_READER_TIMEOUT_S, self.context):
                self.get_logger().error(f"no failure monitor matched to {self.loss_pub.topic_name}; "
                                        f"the losses of rollout {msg.rollout_id} are lost")
            self.loss_pub.publish(StepLossBatch(header=msg.header, rollout_id=msg.rollout_id,
                                                step=msg.step, episode_ids=ids,
                                                losses=f64_field(losses),
                                                action_dim=self.action_width,
                                                actions=f64_field(actions)))

    def _watch_step(self, msg: ObservationBatch, observations: np.ndarray, actions: np.ndarray,
                    losses: np.ndarray) -> None:
        """One step of a watched rollout (episodes from 0 in reset order, all from step 0)."""
        if self.watch is None:
            self.get_logger().error(f"{self.cfg.method} has no watch; step dropped")
            return
        if msg.step == 0:
            self.watch.begin(len(msg.episode_ids))
            self.watching = msg.rollout_id
        if self.watching != msg.rollout_id:
            self.get_logger().error(f"step {msg.step} of rollout {msg.rollout_id} arrived while "
                                    f"rollout {self.watching} is watched; dropped")
            return
        episodes = np.asarray(msg.episode_ids, np.int64)
        self.watch.step(episodes, np.full(len(episodes), msg.step), observations, actions,
                        losses, rows(msg.privileged, msg.privileged_dim))

    def _prepare_watch(self, req: PrepareWatch.Request, res: PrepareWatch.Response):
        try:
            if self.watch is None:
                raise ValueError(f"{self.cfg.method} reads no watch")
            t0 = time.perf_counter()
            with self.lock:
                if self.policy.net is None:
                    raise ValueError("the watch is prepared after the first fit")
                self.watch.prepare_round(PolicySide(self.task, self.policy, self.cfg.obs,
                                                    self.data, req.fit_seed))
            res.ok, res.seconds = True, time.perf_counter() - t0
        except ValueError as err:
            res.ok, res.message = False, str(err)
        return res

    def _watch_result(self, req: WatchResult.Request, res: WatchResult.Response):
        try:
            with self.lock:
                if self.watch is None or self.watching != req.rollout_id:
                    raise ValueError(f"rollout {req.rollout_id} was not watched here")
                found = self.watch.end(np.asarray(req.successes, bool))
                self.watching = None
            res.ok, res.found = True, found.found
            res.episode, res.step, res.signal = found.episode, found.step, found.signal
            res.candidates, res.n_failed = found.candidates, found.n_failed
            res.episode_failed = found.episode_failed
            res.state_length = found.states.shape[1] if found.states.size else 0
            res.states = f64_field(found.states.ravel())
        except ValueError as err:
            res.ok, res.message = False, str(err)
        return res

    def _fit(self, req: Fit.Request, res: Fit.Response) -> Fit.Response:
        try:
            demos = [validate.demonstration(d, self.task, self.cfg.obs) for d in req.demonstrations]
            with self.lock:
                if req.reset_dataset:  # a new run: a new D and a new watch
                    self.data = Dataset()
                    self._answered.clear()
                    self.watch = make_watch(self.cfg)
                for demo in demos:
                    self.data.add(demo)
                if len(self.data) == 0:
                    raise ValueError("D is empty: send demonstrations with the first fit")
                self._actor_rollout = None  # chunks of the old fit are not executed on
                res.eta, res.fit_seconds = fit_policy(self.policy, self.data, req.seed,
                                                      self.cfg.flag.eta_quantile)
            res.ok = True
            res.dataset_demonstrations = len(self.data)
            res.dataset_samples = self.data.samples
            self.get_logger().info(f"fit on {len(self.data)} demonstrations ({self.data.samples} "
                                   f"samples): eta {res.eta:.4g}, {res.fit_seconds:.1f} s")
        except ValueError as err:
            res.ok, res.message = False, str(err)
        return res

    def _loss(self, req: TrajectoryLoss.Request, res: TrajectoryLoss.Response):
        try:
            traj = validate.demonstration(req.trajectory, self.task, self.cfg.obs)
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
