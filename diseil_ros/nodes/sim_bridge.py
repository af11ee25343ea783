"""sim_bridge: owns the simulator; streams batched rollouts in lock-step.

Each step it publishes one ObservationBatch (observations and privileged state of every
live episode) and waits for the ActionBatch of the controller named in the request (the
policy node or the expert relay), as fast as the simulator allows: the rollout service
takes the actions itself, straight from the subscription's wait set (nodes.workarounds.direct).
The episodes' starts and ends go out as one EpisodeEvents message each. Services:
rollout, reset to a configuration, restore an anchor.
"""
from __future__ import annotations

import math
import time

import numpy as np
from rclpy.node import Node

from diseil_ros.config import MAX_EPISODES
from diseil_ros.core.types import Start
from diseil_ros.msg import ActionBatch, EpisodeEvents, ObservationBatch
from diseil_ros.nodes import topics, validate
from diseil_ros.recording.encode import demonstration_msg, f64_field, pack_observations
from diseil_ros.recording.decode import f64, rows, unpack_actions
from diseil_ros.nodes.workarounds.direct import DirectReader
from diseil_ros.nodes.params import SIM_BRIDGE_PARAMETERS, declare_node_parameters, declare_run_config
from diseil_ros.nodes.services import serve
from diseil_ros.nodes.lifecycle import shutting_down, spin, wait_for_subscribers
from diseil_ros.nodes.qos import STREAM_QOS
from diseil_ros.srv import ResetToConfig, RestoreAnchor, Rollout
from diseil_ros.tasks import InvalidConfiguration, make_task
from diseil_ros.tasks.base import ExpertTrajectory, TaskState, drive


class SimBridge(Node):
    def __init__(self) -> None:
        super().__init__("sim_bridge")
        cfg = declare_run_config(self, ["task", "obs", "expert"])
        self.teaching = cfg.expert == "teacher"
        # the ids run, per coordinator run (a node's own rollouts: run ""), refused again
        self.rollout_ids: dict[str, set[int]] = {}
        self.task = make_task(cfg.task, cameras=cfg.obs == "image")
        self.obs_kind = cfg.obs
        own = declare_node_parameters(self, SIM_BRIDGE_PARAMETERS)
        self.step_timeout = own["step_timeout_s"]
        self.resend_after = own["resend_after_s"]
        self.min_subscribers = own["min_observation_subscribers"]
        self.obs_pubs = {
            "policy": self.create_publisher(ObservationBatch, topics.OBSERVATIONS, STREAM_QOS),
            "screening": self.create_publisher(ObservationBatch, topics.SCREENING_OBSERVATIONS,
                                               STREAM_QOS),
            "expert": self.create_publisher(ObservationBatch, topics.EXPERT_OBSERVATIONS, STREAM_QOS),
        }
        self.event_pub = self.create_publisher(EpisodeEvents, topics.EPISODE_EVENTS, STREAM_QOS)
        self.actions = DirectReader(self.context, "actions", under=self)
        self.actions.subscribe(ActionBatch, topics.ACTIONS, STREAM_QOS)
        self.readers = [self.actions]
        serve(self, Rollout, topics.ROLLOUT, self._rollout)
        serve(self, ResetToConfig, topics.RESET_TO_CONFIG, self._reset)
        serve(self, RestoreAnchor, topics.RESTORE_ANCHOR, self._restore)
        self.get_logger().info(f"sim_bridge ready: task={cfg.task} obs={cfg.obs}")

    # lock-step ------------------------------------------------------------------------
    def _exchange(self, obs_msg: ObservationBatch, ids: list[int], wait_s: float) -> np.ndarray:
        answer = self._answer_to(obs_msg, wait_s)
        if list(answer.episode_ids) != ids:
            raise ValueError(f"the {obs_msg.controller}'s actions name episodes "
                             f"{list(answer.episode_ids)}, expected {ids}")
        if answer.action_dim != self.task.action_width:
            raise ValueError(f"the {obs_msg.controller} sent {answer.action_dim}-D actions; "
                             f"{self.task.name} takes {self.task.action_width}-D")
        return unpack_actions(answer.actions, answer.action_dim)

    def _answer_to(self, obs_msg: ObservationBatch, wait_s: float) -> ActionBatch:
        """Publish a step, resending it every ``resend_after`` seconds, until its actions
        come back (within ``wait_s``, without limit when it is infinite); actions for any
        other step (answers to a resent step, a second page's key) are dropped."""
        publisher = self.obs_pubs[self._stream(obs_msg.controller, obs_msg.purpose)]
        pending = (obs_msg.rollout_id, obs_msg.step)
        give_up = time.monotonic() + wait_s
        while True:
            publisher.publish(obs_msg)
            resend = min(give_up, time.monotonic() + self.resend_after)
            while (left := resend - time.monotonic()) > 0 and not shutting_down(self.context):
                answer = self.actions.take(left)
                if answer is not None and (answer.rollout_id, answer.step) == pending:
                    return answer
            if shutting_down(self.context):
                raise TimeoutError(f"shutting down at step {obs_msg.step} of rollout "
                                   f"{obs_msg.rollout_id}")
            if time.monotonic() >= give_up:
                raise TimeoutError(f"no {obs_msg.controller} answered step {obs_msg.step} of "
                                   f"rollout {obs_msg.rollout_id} within {wait_s:.0f} s "
                                   f"(timed out)")

    @staticmethod
    def _stream(controller: str, purpose: str) -> str:
        """Which observation topic a step goes out on: the expert's, the screening one
        (read by the policy and the failure monitor), or the policy's outcome-only one."""
        if controller in (topics.EXPERT, topics.TEACHER):
            return "expert"
        return "screening" if purpose == topics.MONITORED_PURPOSE else "policy"

    def _wait_for_listeners(self, controller: str, purpose: str) -> None:
        """Hold the rollout until its readers are matched with this node's publishers.

        The controller is waited for a few seconds only, since a step it missed is resent.
        A screening rollout, whose every event and step the failure monitor must read
        once, waits up to the step timeout and is refused if the monitor is not there.
        """
        stream = self._stream(controller, purpose)
        obs = self.obs_pubs[stream]
        if stream != "screening":
            wait_for_subscribers(obs, self.min_subscribers, 5.0, self.context)
            return
        # the policy and the failure monitor read the observations; the monitor the events
        if not (wait_for_subscribers(obs, self.min_subscribers + 1, self.step_timeout,
                                     self.context)
                and wait_for_subscribers(self.event_pub, 1, self.step_timeout, self.context)):
            raise TimeoutError(
                f"no failure monitor matched to {obs.topic_name} and {self.event_pub.topic_name} "
                f"within {self.step_timeout:.0f} s; the screening rollout would be lost")

    # services -------------------------------------------------------------------------
    def _rollout(self, req: Rollout.Request, res: Rollout.Response) -> Rollout.Response:
        try:
            self._run(req, res)
            res.ok = True
            self.get_logger().info(
                f"rollout {req.rollout_id} ({req.purpose}, {req.controller}): "
                f"{len(res.successes)} episodes, {sum(res.successes)} succeeded")
        except (InvalidConfiguration, ValueError, TimeoutError) as err:
            res.ok, res.message, res.timed_out = False, str(err), isinstance(err, TimeoutError)
            self.get_logger().warning(f"rollout {req.rollout_id} refused: {err}")
        return res

    def _run(self, req: Rollout.Request, res: Rollout.Response) -> None:
        if req.controller not in topics.CONTROLLERS:
            raise ValueError(f"controller must be one of {sorted(topics.CONTROLLERS)}, "
                             f"got {req.controller!r}")
        if req.purpose not in topics.PURPOSES:
            raise ValueError(f"purpose must be one of {sorted(topics.PURPOSES)}, got {req.purpose!r}")
        if (req.controller == topics.POLICY) != (req.purpose in topics.POLICY_PURPOSES):
            who = "the policy" if req.purpose in topics.POLICY_PURPOSES else "the expert or a teacher"
            raise ValueError(f"a {req.purpose} rollout is controlled by {who}, not {req.controller}")
        if req.controller == topics.TEACHER and not self.teaching:
            raise ValueError("controller teacher: this run has no teacher (expert is not "
                             "'teacher'), so no one would answer its steps")
        if len(req.anchors) and len(req.configs):
            raise ValueError("a rollout starts from configs or from anchors, not both")
        given, width = (req.anchors, req.anchor_length) if len(req.anchors) else \
            (req.configs, req.config_length)
        if width and len(given) // width > MAX_EPISODES:
            raise ValueError(f"a rollout holds at most {MAX_EPISODES} episodes; this one "
                             f"{len(given) // width}")
        if len(req.anchors):
            anchors = rows(req.anchors, req.anchor_length)
            state = self.task.restore(anchors)
            configs = self.task.configs_of(state)
            starts = [Start(c, a, int(t)) for c, a, t in zip(configs, anchors, state.t)]
        else:
            configs = self.task.validate(rows(req.configs, req.config_length))
            state = self.task.reset(configs)
            starts = [Start(c) for c in configs]
        b = state.batch
        if b == 0:
            raise ValueError("a rollout needs at least one episode")
        if req.record_trajectory and b != 1 and req.max_steps != 1:
            raise ValueError("record_trajectory runs a batch of one, or one step of a batch")
        ids = [req.first_episode_id + i for i in range(b)]
        if ids[-1] >= 2**32:
            raise ValueError(f"episode ids from {req.first_episode_id} overflow uint32")
        wait_s = validate.wait_seconds(req.step_timeout_s, "step_timeout_s", math.inf
                                       if req.controller == topics.TEACHER else self.step_timeout,
                                       limit=math.inf)
        ran = self.rollout_ids.setdefault(req.run, set())
        if req.rollout_id in ran:
            raise ValueError(f"rollout_id {req.rollout_id} was run before in this run; every "
                             "rollout needs its own id (its streams and failures are read by it)")
        self._wait_for_listeners(req.controller, req.purpose)
        ran.add(req.rollout_id)
        events = EpisodeEvents(rollout_id=req.rollout_id, event=EpisodeEvents.START,
                               purpose=req.purpose, from_anchor=starts[0].from_anchor,
                               episode_ids=ids, config_length=configs.shape[1],
                               configs=f64_field(configs.ravel()))
        events.header.stamp = self.get_clock().now().to_msg()
        self.event_pub.publish(events)
        expert = req.controller in (topics.EXPERT, topics.TEACHER)
        lengths = np.zeros(b, np.int64)
        recorded_obs: list[np.ndarray] = []
        recorded_actions: list[np.ndarray] = []
        recorded_states: list[np.ndarray] = []
        step = 0

        def controller(state: TaskState, live: np.ndarray) -> np.ndarray:
            nonlocal step
            obs = self.task.observe(state, self.obs_kind)[live]
            msg = ObservationBatch(rollout_id=req.rollout_id, step=step, controller=req.controller,
                                   purpose=req.purpose, episode_ids=[ids[i] for i in live])
            msg.header.stamp = self.get_clock().now().to_msg()
            pack_observations(obs, msg)
            privileged = self.task.anchor(state)[live]
            msg.privileged_dim = privileged.shape[1]
            msg.privileged = f64_field(privileged.ravel())
            actions = self._exchange(msg, [ids[i] for i in live], wait_s)
            if req.record_trajectory:
                recorded_obs.extend(obs)
                recorded_actions.extend(actions)
                recorded_states.extend(privileged)
            lengths[live] += 1
            step += 1
            return actions

        state = drive(self.task, state, controller, expert=expert,
                      max_steps=req.max_steps or None)
        final = self.task.anchor(state)
        successes, steps_taken = [bool(s) for s in state.success], [int(n) for n in lengths]
        events.event = EpisodeEvents.END
        events.success, events.lengths = successes, steps_taken
        events.state_length = final.shape[1]
        events.final_states = f64_field(final.ravel())
        events.header.stamp = self.get_clock().now().to_msg()
        self.event_pub.publish(events)
        res.episode_ids, res.successes, res.lengths = ids, successes, steps_taken
        if req.record_trajectory:
            if not recorded_actions:
                raise ValueError("the episode was already finished")
            traj = ExpertTrajectory(np.stack(recorded_obs), np.asarray(recorded_actions),
                                    bool(state.success[0]), np.stack(recorded_states))
            res.trajectory = demonstration_msg(traj, 0, starts[0])

    def _reset(self, req: ResetToConfig.Request, res: ResetToConfig.Response):
        return self._privileged_at(Start(f64(req.config)), res)

    def _restore(self, req: RestoreAnchor.Request, res: RestoreAnchor.Response):
        anchor = f64(req.anchor)
        return self._privileged_at(Start(np.zeros(0), anchor), res)

    def _privileged_at(self, start: Start, res):
        """The privileged state at ``start`` (a reset or a restore), or the reason why not."""
        try:
            res.ok, res.privileged = True, self.task.anchor(self.task.begin(start))[0].tolist()
        except (InvalidConfiguration, ValueError) as err:
            res.ok, res.message = False, str(err)
        return res


def main(args: list[str] | None = None) -> None:
    spin(SimBridge, args)


if __name__ == "__main__":
    main()
