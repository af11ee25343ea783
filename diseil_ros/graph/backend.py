"""The graph backend of ``runner.loop``: one method per remote call to the node graph
(the shape of nav2's BasicNavigator), and every round written to its own MCAP bag.

The round's stages go to the nodes that own them: screening to sim_bridge and the failure
monitor, partition to the clusterer, prescription to the prescriber, a method's watch to
the policy node; the expert is the expert relay. What the nodes answer is kept as the
messages they sent, so a round's bag holds exactly what crossed the graph.
"""
from __future__ import annotations

import os
import sys
import time
import uuid
from pathlib import Path
from typing import Any, NoReturn
from collections.abc import Callable

import numpy as np

from diseil_ros.acquisition.base import (Acquisition, Allocated, Prescribed, Screened, Sent,
                                         StageSeconds, Stages, WatchResult as Found)
from diseil_ros.config import RunConfig
from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.prioritize import ClusterMemory
from diseil_ros.core.records import Checkpoint, HeldOut, RoundRecord, RunStart
from diseil_ros.core.types import Start
from diseil_ros.msg import Demonstration, RunInfo
from diseil_ros.nodes import topics
from diseil_ros.graph.children import Children
from diseil_ros.graph.live_topics import live_publishers
from diseil_ros.recording.encode import f32_field, memory_msgs, start_msg, without_trajectory
from diseil_ros.graph.restarts import Restarts
from diseil_ros.nodes.teacher_desk import TEACHER_WAIT_S
from diseil_ros.nodes.services import PeerDied, call, graph_services, rollout_wait_s
from diseil_ros.run.folder import RunFailed
from diseil_ros.recording.round_recorder import RoundRecorder, evaluation_msg
from diseil_ros.recording.bags import prepare_recording
from diseil_ros.recording.decode import allocation, failure, memory_entries, prescription, rows
from diseil_ros.recording.replay import ReadAhead
from diseil_ros.recording.resume import RecordedRun
from diseil_ros.runner.backend import RoundLost, TeacherAbsent
from diseil_ros.srv import (Demonstrate, Fit, GetFailures, Partition, Prescribe, PrepareWatch,
                            Rollout, TrajectoryLoss, WatchResult)
from diseil_ros.tasks import make_task

# What each step of the run needs, in the order the run reaches them: the expert's D0
# demonstrations, then the first fit and held-out evaluation, then the rounds. The run starts
# on the first set, so the nodes that import torch or scikit-learn come up meanwhile.
D0_NEEDS = (["rollout", "demonstrate"],
            [(topics.EXPERT_OBSERVATIONS, "subscribers", 1), (topics.ACTIONS, "publishers", 1),
             (topics.ACTIONS, "subscribers", 1)])
FIT_NEEDS = (["fit"], [(topics.OBSERVATIONS, "subscribers", 1), (topics.ACTIONS, "publishers", 2)])
ROUND_NEEDS = (["loss", "failures", "partition", "prescribe", "prepare_watch", "watch_result"],
               [(topics.SCREENING_OBSERVATIONS, "subscribers", 2),
                (topics.STEP_LOSS, "subscribers", 1),
                (topics.EPISODE_EVENTS, "subscribers", 1)])
BACKEND_SERVICES = {*D0_NEEDS[0], *FIT_NEEDS[0], *ROUND_NEEDS[0]}  # what the run calls


# A fit waits as long as its work needs, whatever the service timeout: this much per step of
# each learner it trains (an image fit takes about 35 ms a step on this CPU); a rollout, per
# episode-step (``services.rollout_wait_s``). A dead node is noticed at once (``alive``).
SECONDS_PER_TRAIN_STEP = 0.5
LEARNERS_PER_FIT = 3  # the policy and SafeDAgger's two cross-fitted safety learners


class GraphBackend:
    """Backend and Stages over service proxies, driven from a coordinator node."""

    def __init__(self, node: Any, cfg: RunConfig, out: Path, children: Children | None,
                 timeout: float, startup_timeout: float,
                 on_nodes_started: Callable[[], None] = lambda: None) -> None:
        self.node, self.cfg, self.out = node, cfg, out
        self.run_token = uuid.uuid4().hex  # this run's rollouts, to the bridge (ids run once)
        self.children, self.timeout = children, timeout
        self.on_nodes_started = on_nodes_started
        self.task = make_task(cfg.task)
        self.stages: Stages = self
        # resolved names: a message that names a service says where it was looked for
        self.clients = {name: node.create_client(srv, node.resolve_service_name(service))
                        for name, (srv, service) in graph_services().items()
                        if name in BACKEND_SERVICES}
        self.startup_timeout = startup_timeout
        self.startup_deadline = time.monotonic() + startup_timeout
        self.read_bag = ReadAhead()  # the summary decodes the bags prefetched during fits
        self.ready: set[str] = set()
        self.info: RunInfo | None = None
        self.last_bag: Path | None = None
        self.restarts = Restarts(node, children)
        self.live_publishers = live_publishers(node)
        self.recorder = RoundRecorder(cfg, out, self._publish_live)
        self.rounds_started = False  # from here on a node that dies is restarted
        self.round_in_progress = 0
        self.attempt = 0  # of the round in progress: 0 first, then one per restart

    def _publish_live(self, topic: str, msg: Any) -> None:
        if topic in self.live_publishers:  # not the failures: their monitor publishes them
            self.live_publishers[topic].publish(msg)

    def resume(self, run: RecordedRun) -> list[Demonstration]:
        """Continue ``run``: its RunInfo for the bags to come, and D as messages."""
        self.recorder.resume(run)
        self.info = self.recorder.info
        self.round_in_progress = self.recorder.round_in_progress
        return run.demonstrations()

    def end_rounds(self) -> None:
        if self.children is not None:
            self.children.interrupt()  # they stop while the summary is read back

    # plumbing ---------------------------------------------------------------------------
    def alive(self) -> str | None:
        return self.children.dead() if self.children is not None else None

    def call(self, name: str, request: Any, meanwhile: Callable[[], None] | None = None) -> Any:
        try:
            response = call(self.clients[name], request, self.deadline(name, request),
                            self.alive, meanwhile)
        except PeerDied as err:
            self._recover(err)
        if not getattr(response, "ok", True):
            if name == "demonstrate" and response.timed_out:
                raise TeacherAbsent(response.message)
            raise RunFailed(f"{self.clients[name].srv_name} refused the request: {response.message}")
        return response

    def deadline(self, name: str, request: Any = None) -> float:
        """Seconds to wait for a service; a prescription with models may make 2 kappa + J_max
        calls, each allowed the client's timeout and retries; a teacher answers and
        demonstrates in their own time; a fit, a rollout or an expert's demonstration gets
        what its size needs."""
        if self.cfg.expert == "teacher" and name in ("prescribe", "demonstrate"):
            return TEACHER_WAIT_S
        if name == "fit":
            steps = (self.cfg.diffusion.train_steps if self.task.action_kind == "continuous"
                     else self.cfg.policy.max_train_steps)
            return max(self.timeout, SECONDS_PER_TRAIN_STEP * LEARNERS_PER_FIT * steps)
        if name == "rollout" and request is not None:
            width = request.config_length if len(request.configs) else request.anchor_length
            episodes = len(request.configs or request.anchors) // max(1, width)
            steps = request.max_steps or (self.task.expert_step_limit
                                          if request.controller == Rollout.Request.EXPERT
                                          else self.task.horizon)
            return rollout_wait_s(self.timeout, episodes, steps)
        if name == "demonstrate" and request is not None and not len(request.label_states):
            return self.timeout + rollout_wait_s(  # the relay's rollout, then its answer
                self.timeout, 1, request.max_steps or self.task.expert_step_limit)
        if name != "prescribe" or not self.cfg.prescribe.uses_models:
            return self.timeout
        r = self.cfg.reasoning
        calls = 2 * self.cfg.prescribe.kappa + self.cfg.prescribe.j_max
        return max(self.timeout, self.timeout + calls * r.timeout_s * (r.max_retries + 1))

    def need(self, stage: str, needs: tuple[list[str], list[tuple[str, str, int]]]) -> None:
        """Wait once per run until ``stage``'s services answer and its streams are matched,
        within the start-up timeout counted from the run's start."""
        if stage in self.ready:
            return
        services, streams = needs
        for name in services:
            self._wait_for_service(self.clients[name])
        for topic, side, count in streams:
            self._wait_for_stream(topic, side, count)
        self.ready.add(stage)

    def _wait_for_service(self, client: Any) -> None:
        self._wait_until(client.service_is_ready, lambda: (
            f"service {client.srv_name} did not come up within {self.startup_timeout:.0f} s"))

    def _wait_for_stream(self, topic: str, side: str, count: int) -> None:
        counter = self.node.count_subscribers if side == "subscribers" else self.node.count_publishers
        self._wait_until(lambda: counter(topic) >= count,
                         lambda: f"{topic} has {counter(topic)} {side}, expected {count}")

    def _recover(self, err: PeerDied) -> NoReturn:
        """A node died: once the rounds run, restart it (``graph.restarts``), wait for the
        graph to be whole again and lose the round (``RoundLost``: the loop runs it again);
        before, or past the restart limit, the run stops (resumable from its bags)."""
        if self.children is None or not self.rounds_started or self.children.interrupted:
            raise err
        if not self.children.dead_names():
            raise err
        while dead := self.children.dead_names():
            try:
                self.restarts.restart(dead, self.round_in_progress, str(err))
            except RunFailed as stop:
                raise RunFailed(f"{stop}; continue it with: diseil run --resume {self.out}"
                                ) from None
            self.on_nodes_started()
            self.ready.clear()
            self.startup_deadline = time.monotonic() + self.startup_timeout
            try:
                for stage, needs in (("d0", D0_NEEDS), ("fit", FIT_NEEDS), ("rounds", ROUND_NEEDS)):
                    self.need(stage, needs)
            except PeerDied as again:
                err = again
        self.attempt += 1
        raise RoundLost(str(err).splitlines()[0]) from None

    def _wait_until(self, ready: Callable[[], bool], failure: Callable[[], str]) -> None:
        while not ready():
            if (message := self.alive()):
                raise PeerDied(message)
            if time.monotonic() > self.startup_deadline:
                raise RunFailed(failure())
            time.sleep(0.02)

    def rollout_id(self, rollout_id: int) -> int:
        """``rollout_id`` as numbered in this attempt of the round (``topics``)."""
        return topics.attempt_rollout_id(rollout_id, self.attempt)

    def rollout(self, rollout_id: int, purpose: str, configs: np.ndarray) -> Any:
        """A rollout of the policy; ``rollout_id`` already numbered for this attempt."""
        req = Rollout.Request(rollout_id=rollout_id, run=self.run_token, purpose=purpose,
                              controller=topics.POLICY,
                              config_length=configs.shape[1],
                              configs=np.asarray(configs, float).ravel().tolist())
        return self.call("rollout", req)

    # the backend ------------------------------------------------------------------------
    def demonstrate(self, round_index: int, start: Start,
                    max_steps: int | None = None) -> Demonstration:
        self.need("d0", D0_NEEDS)
        req = Demonstrate.Request(round_index=round_index, start=start_msg(start),
                                  max_steps=max_steps or 0)
        if round_index:
            self.tell_teacher(round_index, "the teacher demonstrates from the accepted start")
        demo = self.call("demonstrate", req).demonstration
        return self.recorder.live("/diseil/demonstration" if round_index else
                                  "/diseil/d0_demonstrations", demo)

    def label_states(self, round_index: int, states: np.ndarray) -> Demonstration:
        req = Demonstrate.Request(round_index=round_index, state_length=states.shape[1],
                                  label_states=np.asarray(states, float).ravel().tolist())
        return self.recorder.live("/diseil/demonstration", self.call("demonstrate", req).demonstration)

    def visited_states(self, demo: Demonstration) -> np.ndarray:
        return rows(demo.privileged, demo.privileged_dim)

    def goodness(self, demo: Demonstration) -> float:
        scored = self.call("loss", TrajectoryLoss.Request(trajectory=demo))
        demo.step_loss = f32_field(scored.losses)  # recorded with the demonstration
        return float(scored.mean_loss)

    def fit(self, seed: int, demos: list[Demonstration],
            new_dataset: bool = False) -> tuple[float, float]:
        if new_dataset:
            if self.children is not None and self.children.later:
                self.children.start_later()
                self.on_nodes_started()
            prepare_recording()  # while the policy node is still loading
            self.need("fit", FIT_NEEDS)
        last = self.last_bag
        # the previous round's bag is decoded for the summary while the policy refits
        fit = self.call("fit", Fit.Request(seed=seed, reset_dataset=new_dataset,
                                           demonstrations=demos),
                        meanwhile=(lambda: self.read_bag.prefetch(last)) if last else None)
        if new_dataset and self.info is not None and not self.rounds_started:  # resumed
            self.need("d0", D0_NEEDS)
            self.need("rounds", ROUND_NEEDS)
            self.rounds_started = True
        return float(fit.eta), float(fit.fit_seconds)

    def evaluate(self, round_index: int, configs: np.ndarray) -> HeldOut:
        res = self.rollout(self.rollout_id(topics.heldout_rollout_id(round_index)), topics.HELDOUT,
                           configs)
        successes = [bool(s) for s in res.successes]
        return HeldOut(tuple(successes), self.recorder.live(
            "/diseil/evaluation", evaluation_msg(round_index, successes)))

    # the stages -------------------------------------------------------------------------
    def screen(self, round_index: int, pool: int, configs: np.ndarray, eta: float) -> Screened:
        t0 = time.perf_counter()
        rollout_id = self.rollout_id(topics.screening_rollout_id(round_index, pool))
        screened = self.rollout(rollout_id, topics.SCREENING, configs)
        t1 = time.perf_counter()
        records = self.call("failures", GetFailures.Request(
            rollout_id=rollout_id, round_index=round_index, eta=eta,
            run_length=self.cfg.flag.run_length, episode_ids=list(screened.episode_ids),
            timeout_s=min(30.0, self.timeout / 2))).failures
        return Screened([failure(f) for f in records],
                        StageSeconds(t1 - t0, time.perf_counter() - t1), Sent(tuple(records)))

    @staticmethod
    def light_failures(screened: Screened) -> list[Any]:
        """The round's failure records without their trajectories (the bag keeps those)."""
        return [without_trajectory(r) for r in screened.sent.failures]

    def allocate(self, round_index: int, screened: Screened,
                 memory: ClusterMemory) -> Allocated:
        res = self.call("partition", Partition.Request(
            round_index=round_index, failures=self.light_failures(screened),
            memory=memory_msgs(memory.entries)))
        mode_set = self.recorder.live("/diseil/mode_set", res.mode_set)
        memory.entries = memory_entries(res.memory)
        return Allocated(allocation(mode_set), Sent(mode_set=mode_set))

    def prescribe(self, round_index: int, allocated: Allocated, screened: Screened,
                  coverage: CoverageRecord) -> Prescribed:
        covered = np.asarray(coverage.descriptors, float)
        self.tell_teacher(round_index, "waiting for the teacher to answer the proposal")
        res = self.call("prescribe", Prescribe.Request(
            round_index=round_index, mode_set=allocated.sent.mode_set,
            failures=self.light_failures(screened),
            coverage_dim=covered.shape[1] if covered.size else 0,
            coverage=covered.ravel().tolist()))
        calls = tuple(self.recorder.live("/diseil/reasoning_calls", c) for c in res.calls)
        sent = self.recorder.live("/diseil/prescription", res.prescription)
        return Prescribed(prescription(sent), calls, Sent(prescription=sent, calls=calls))

    def tell_teacher(self, round_index: int, what: str) -> None:
        """On the terminal: what the run waits for, and where the teacher answers it."""
        if self.cfg.expert != "teacher":
            return
        namespace = self.node.get_namespace()
        where = (f"diseil teach with ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}"
                 + (f" --namespace {namespace}" if namespace != "/" else ""))
        limit = self.cfg.teacher.idle_timeout_s
        wait = f"up to {limit:g} s" if limit else "for as long as it takes"
        print(f"coordinator: round {round_index}: {what} at the station ({where}); it waits "
              f"{wait}", file=sys.stderr, flush=True)

    def prepare_watch(self, round_index: int, fit_seed: int) -> None:
        self.call("prepare_watch", PrepareWatch.Request(round_index=round_index, fit_seed=fit_seed))

    def watched_rollout(self, round_index: int, pool: int, configs: np.ndarray) -> Found:
        rollout_id = self.rollout_id(topics.watched_rollout_id(round_index, pool))
        rolled = self.rollout(rollout_id, topics.WATCHED_PURPOSE, configs)
        res = self.call("watch_result", WatchResult.Request(
            rollout_id=rollout_id, successes=list(rolled.successes)))
        return Found(res.found, res.episode, res.step, res.signal, res.candidates, res.n_failed,
                     rows(res.states, res.state_length), res.episode_failed)

    # recording --------------------------------------------------------------------------
    def _recorded(self) -> None:
        self.last_bag = self.recorder.last_bag
        self.round_in_progress, self.attempt = self.recorder.round_in_progress, 0

    def record_start(self, start: RunStart, d0: list[Demonstration], heldout: HeldOut,
                     expert_seconds: float, fit_seconds: float, shared_seconds: float,
                     checkpoint: Checkpoint, elapsed: float) -> None:
        self.recorder.start(start, d0, heldout, expert_seconds, fit_seconds, shared_seconds,
                            checkpoint, elapsed)
        self.info = self.recorder.info
        self._recorded()
        self.node.get_logger().info(f"round 0: held-out SR {heldout.success_rate:.3f}")
        self.need("rounds", ROUND_NEEDS)
        self.rounds_started = True

    def record_round(self, record: RoundRecord, acquisition: Acquisition, demo: Demonstration,
                     heldout: HeldOut, checkpoint: Checkpoint, elapsed: float) -> None:
        self.recorder.round(record, acquisition, demo, heldout, checkpoint, elapsed)
        self._recorded()
        self.node.get_logger().info(
            f"round {record.round}: "
            f"{record.n_failures if record.n_failures is not None else '-'} failures, "
            f"{record.prescription_kind} ep{record.cited_episode_ids}, "
            f"held-out SR {record.success_rate:.3f}")

    def record_stop(self, round_index: int, demonstrations_used: int, eta: float,
                    reason: str, elapsed: float) -> None:
        self.recorder.stop(round_index, demonstrations_used, eta, reason, elapsed)
        self._recorded()
