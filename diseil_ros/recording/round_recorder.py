"""Each round's bag, from the messages of the round: the graph's as its nodes sent them,
an in-process run's converted from its core types (``recording.encode``), so both backends
write the same bags and ``diseil replay`` and ``diseil run --resume`` read either.

Every message carries the time it happened in ``header.stamp`` (set when it arrived or,
at the latest, when its round closed), and the bag logs it at that time, so a bag's
timeline is the run's. ``publish`` sends each message live as well, once (the graph's
coordinator publishes on the recorded topics; an in-process run publishes nothing)."""
from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import yaml

from diseil_ros.acquisition.base import Acquisition
from diseil_ros.config import RunConfig, to_ros_parameters
from diseil_ros.core.records import Checkpoint, HeldOut, RoundRecord, RunStart
from diseil_ros.msg import Evaluation, RoundReport, RunInfo
from diseil_ros.reasoning.client import CallRecord
from diseil_ros.recording.encode import (checkpoint_msg, failure_msg, mode_set_msg,
                                         prescription_msg, query_msg, reasoning_call_msg)
from diseil_ros.recording.bags import BAG_SCHEMA, RoundBag
from diseil_ros.recording.resume import RecordedRun


def serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


def evaluation_msg(round_index: int, successes: list[bool]) -> Evaluation:
    return Evaluation(round_index=round_index, n_episodes=len(successes), successes=successes,
                      success_rate=sum(successes) / len(successes) if successes else 0.0)


def evaluation_of(heldout: HeldOut, round_index: int) -> Evaluation:
    """The Evaluation message as it was published (graph), or built from the outcomes."""
    if isinstance(heldout.sent, Evaluation):
        return heldout.sent
    return evaluation_msg(round_index, list(heldout.successes))


def evidence_msgs(acquisition: Acquisition, round_index: int,
                  eta: float) -> list[tuple[str, Any]]:
    """What the method saw and decided, by topic: the messages as they crossed the graph
    (``acquisition.sent``) or, in process, the core values encoded as the nodes encode
    them before they send them."""
    sent, r, failures = acquisition.sent, round_index, acquisition.failures or []
    messages: list[tuple[str, Any]] = [("/diseil/failures", m) for m in (
        sent.failures or [failure_msg(f, r, eta) for f in failures])]
    if sent.mode_set is not None:
        messages.append(("/diseil/mode_set", sent.mode_set))
    elif acquisition.allocation is not None:
        messages.append(("/diseil/mode_set", mode_set_msg(acquisition.allocation, failures, r)))
    messages += [("/diseil/reasoning_calls", c) for c in (
        sent.calls or [reasoning_call_msg(cast(CallRecord, c), r) for c in acquisition.calls])]
    messages.append(("/diseil/prescription", sent.prescription if sent.prescription is not None
                     else prescription_msg(acquisition.prescription, r)))
    if acquisition.query is not None:
        messages.append(("/diseil/query", query_msg(acquisition.query, r)))
    return messages


def stamp_ns(msg: Any) -> int | None:
    """The message's header stamp in ns, set to now first if it is unset; None without a
    header."""
    header = getattr(msg, "header", None)
    if header is None:
        return None
    if not (header.stamp.sec or header.stamp.nanosec):
        now = time.time_ns()
        header.stamp.sec, header.stamp.nanosec = now // 10**9, now % 10**9
    return int(header.stamp.sec) * 10**9 + int(header.stamp.nanosec)


class RoundRecorder:
    def __init__(self, cfg: RunConfig, out: Path,
                 publish: Callable[[str, Any], None] | None = None) -> None:
        self.cfg, self.out = cfg, out
        self.publish = publish
        self.published: set[int] = set()  # ids of messages already sent live
        self.info: RunInfo | None = None
        self.last_bag: Path | None = None
        self.round_in_progress = 0  # the round whose bag comes next
        self.bag_seconds: dict[int, float] = {}  # round -> time spent serializing and writing

    def resume(self, run: RecordedRun) -> None:
        from rclpy.serialization import deserialize_message

        self.info = deserialize_message(run.run_info, RunInfo)
        self.round_in_progress = len(run.rounds) + 1

    def live(self, topic: str, msg: Any) -> Any:
        """Stamp ``msg`` now and publish it on ``topic`` (once); the message."""
        stamp_ns(msg)
        if self.publish is not None and id(msg) not in self.published:
            self.publish(topic, msg)
            self.published.add(id(msg))
        return msg

    def _bag(self, round_index: int, messages: list[tuple[str, Any]]) -> None:
        t0 = time.perf_counter()
        with RoundBag(self.out, round_index) as bag:
            self.live("/diseil/run_info", self.info)
            bag.write("/diseil/run_info", serialize(self.info), stamp_ns(self.info))
            for topic, msg in messages:
                self.live(topic, msg)
                bag.write(topic, serialize(msg), stamp_ns(msg))
        self.published.clear()
        self.bag_seconds[round_index] = time.perf_counter() - t0
        self.last_bag = bag.path
        self.round_in_progress = round_index + 1

    def start(self, start: RunStart, d0: list[Any], heldout: HeldOut, expert_seconds: float,
              fit_seconds: float, shared_seconds: float, checkpoint: Checkpoint,
              elapsed: float) -> None:
        """Round 0's bag: RunInfo, D0, the initial evaluation and its report."""
        cfg, f = self.cfg, start.fairness
        evaluation = evaluation_of(heldout, 0)
        self.info = RunInfo(
            run_id=start.run_id, task=start.task, obs=start.obs, method=start.method,
            seed=start.seed, budget=start.budget, d0_size=start.d0_size,
            rollouts_per_round=cfg.rollouts_per_round, heldout_size=start.heldout_size,
            d0_sha=f.d0_sha, heldout_sha=f.heldout_sha, expert=f.expert, policy=f.policy,
            config_yaml=yaml.safe_dump(to_ros_parameters(cfg), sort_keys=False),
            package_names=list(start.versions), package_versions=list(start.versions.values()),
            schema_version=BAG_SCHEMA)
        self._bag(0, [*(("/diseil/d0_demonstrations", d) for d in d0),
                      ("/diseil/evaluation", evaluation),
                      ("/diseil/round_report", RoundReport(
                          round_index=0, budget=cfg.budget, budget_unit=cfg.budget_unit,
                          eta_after=checkpoint.eta,
                          success_rate=evaluation.success_rate, expert_seconds=expert_seconds,
                          fit_seconds=fit_seconds, shared_seconds=shared_seconds,
                          run_elapsed_seconds=elapsed)),
                      ("/diseil/checkpoint", checkpoint_msg(checkpoint))])

    def round(self, record: RoundRecord, acquisition: Acquisition, demo: Any,
              heldout: HeldOut, checkpoint: Checkpoint, elapsed: float) -> None:
        """A finished round's bag: what the method saw and decided, the demonstration, the
        evaluation after the refit, the report and the checkpoint."""
        r, t = record.round, record.timings
        evaluation = evaluation_of(heldout, r)
        evaluation.demonstrations = checkpoint.demonstrations_used
        messages = evidence_msgs(acquisition, r, record.eta)
        messages += [("/diseil/demonstration", demo), ("/diseil/evaluation", evaluation),
                     ("/diseil/round_report", RoundReport(
                         round_index=r, demonstrations_used=checkpoint.demonstrations_used,
                         budget=self.cfg.budget, budget_unit=self.cfg.budget_unit,
                         eta=record.eta, goodness=record.goodness,
                         eta_after=checkpoint.eta, success_rate=record.success_rate,
                         rollout_seconds=t.rollout_seconds, method_seconds=t.method_seconds,
                         expert_seconds=t.expert_seconds, fit_seconds=t.fit_seconds,
                         shared_seconds=t.shared_seconds, run_elapsed_seconds=elapsed)),
                     ("/diseil/checkpoint", checkpoint_msg(checkpoint))]
        self._bag(r, messages)

    def stop(self, round_index: int, demonstrations_used: int, eta: float, reason: str,
             elapsed: float) -> None:
        self._bag(round_index, [("/diseil/round_report", RoundReport(
            round_index=round_index, demonstrations_used=demonstrations_used,
            budget=self.cfg.budget, budget_unit=self.cfg.budget_unit,
            eta=eta, stopped=True, stop_reason=reason,
            run_elapsed_seconds=elapsed))])
