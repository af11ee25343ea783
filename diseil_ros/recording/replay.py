"""Rebuild a run's summary from its bags alone.

Decoding uses mcap_ros2 and the schemas embedded in each bag (no ROS build needed). It
also copes with what rosbags' CDR reader rejects (empty float64[] at an offset of 4 mod 8).
The coordinator writes its own summary.json with this same function, from the same bag
files, so a replay reproduces the live summary exactly.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from collections.abc import Callable

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from diseil_ros.config import RunConfig, unwrap_ros_parameters, validate_config
from diseil_ros.core.prescribe import declined_seconds
from diseil_ros.core.records import (Fairness, RoundRecord, RoundTimings, RunEnd, RunStart,
                                     RunSummary,
                                     budget_spent_by, round_record, run_summary)
from diseil_ros.recording import decode
from diseil_ros.recording.bags import check_bag_schema


class DamagedBag(ValueError):
    """A bag file that cannot be read to its end (truncated, garbled)."""


def damaged(path: Path, err: Exception) -> DamagedBag:
    """The one-line account of an unreadable bag file: which file, which round, and what
    that leaves. A round's bag is moved into place only once complete, so a damaged one was
    damaged afterwards (a copy cut short, a disk), and no command rebuilds it."""
    round_name = path.parent.name.replace("round_", "round ") if path.parent.name.startswith(
        "round_") else path.parent.name
    detail = str(err).splitlines()[0] if str(err) else ""
    return DamagedBag(f"{path}: the bag of {round_name} is damaged ({type(err).__name__}"
                      f"{': ' + detail[:160] if detail else ''}); the run cannot be replayed "
                      "or resumed past it (--resume reads every bag); the rounds before it "
                      "are intact")


def read_bag(bag_dir: str | Path) -> dict[str, list[Any]]:
    """{topic: [decoded message, ...]} in log order, for every .mcap file of one bag."""
    out: dict[str, list[Any]] = {}
    files = sorted(Path(bag_dir).glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {bag_dir}")
    for path in files:
        try:
            with open(path, "rb") as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                for _, channel, _, decoded in reader.iter_decoded_messages():
                    out.setdefault(channel.topic, []).append(decoded)
        except (OSError, DamagedBag):
            raise
        except Exception as err:  # mcap and its decoders raise many kinds on a bad file
            raise damaged(path, err) from None
    return out


def round_bags(run_dir: str | Path) -> list[Path]:
    bags = sorted(p for p in Path(run_dir).glob("round_*") if p.is_dir())
    if not bags:
        raise FileNotFoundError(f"{run_dir} holds no round bags")
    return bags


def _one(bag: dict[str, list[Any]], topic: str, where: Path) -> Any:
    items = bag.get(topic, [])
    if len(items) != 1:
        raise ValueError(f"{where}: expected one message on {topic}, found {len(items)}")
    return items[0]


def _round(bag: dict[str, list[Any]], where: Path) -> RoundRecord:
    """A round's record from its bag, through the decoders and the builder the live run
    used (``recording.decode``, ``core.records.round_record``)."""
    report = _one(bag, "/diseil/round_report", where)
    demo = _one(bag, "/diseil/demonstration", where)
    failures = [decode.failure(m) for m in bag["/diseil/failures"]] \
        if "/diseil/failures" in bag else None
    modes = bag.get("/diseil/mode_set")
    queries = bag.get("/diseil/query")
    prescription = decode.prescription(_one(bag, "/diseil/prescription", where))
    return round_record(
        report.round_index, prescription,
        eta=report.eta, goodness=report.goodness, expert_steps=demo.expert_steps,
        expert_success=bool(demo.success), taught_by=getattr(demo, "taught_by", "") or "scripted",
        success_rate=_one(bag, "/diseil/evaluation", where).success_rate,
        timings=RoundTimings(shared_seconds=report.shared_seconds, fit_seconds=report.fit_seconds,
                             expert_seconds=report.expert_seconds,
                             rollout_seconds=report.rollout_seconds,
                             method_seconds=report.method_seconds,
                             teacher_seconds=float(getattr(demo, "teacher_seconds", 0.0)),
                             decision_seconds=float(getattr(demo, "decision_seconds", 0.0)),
                             declined_seconds=declined_seconds(prescription)),
        failures=failures, allocation=decode.allocation(modes[0]) if modes else None,
        calls=bag.get("/diseil/reasoning_calls", []),
        query=decode.query(queries[0]) if queries else None)


class ReadAhead:
    """Round bags decoded ahead of the summary, with ``read_bag`` itself: a coordinator
    decodes each finished round while it waits for the next fit, and the summary at the end
    of the run then decodes only the last round (0.2 s less at the end of a B = 20 run)."""

    def __init__(self) -> None:
        self._decoded: dict[Path, dict[str, list[Any]]] = {}

    def prefetch(self, bag_dir: str | Path) -> None:
        path = Path(bag_dir)
        if path not in self._decoded and path.is_dir():
            self._decoded[path] = read_bag(path)

    def __call__(self, bag_dir: str | Path) -> dict[str, list[Any]]:
        path = Path(bag_dir)
        return self._decoded.pop(path) if path in self._decoded else read_bag(path)


NO_END_RECORD = ("the run has no end record: its coordinator was killed (SIGKILL, out of "
                 "memory) or the machine stopped")


def run_end(run_dir: str | Path, rounds_done: int, spent: bool, stopped_early: str | None
            ) -> RunEnd | None:
    """How the run ended, from its bags and the end the coordinator wrote in manifest.json:
    None (the default of ``run_summary``) when its rounds are all there (``spent``: they
    spent the budget)."""
    if stopped_early or spent:
        return None
    manifest = Path(run_dir) / "manifest.json"
    try:
        ended = json.loads(manifest.read_text()).get("ended")
    except (OSError, ValueError, AttributeError):
        ended = None
    if isinstance(ended, dict) and ended.get("status") in ("interrupted", "crashed"):
        # the round in progress is the first without a bag (the bags, not the coordinator's
        # belief, which a signal can catch between closing a bag and noting it)
        return RunEnd(status=ended["status"], round=rounds_done + 1,
                      reason=str(ended.get("reason") or "") or None)
    return RunEnd(status="crashed", round=rounds_done + 1, reason=NO_END_RECORD)


def run_info_config(info: Any) -> RunConfig:
    """The validated config a RunInfo message records."""
    return validate_config(unwrap_ros_parameters(yaml.safe_load(info.config_yaml)), "run_info config")


@dataclass
class Recorded:
    """A run as its bags hold it: what it is, and the rounds that finished."""

    start: RunStart
    rounds: list[RoundRecord]
    initial_success_rate: float
    initial_shared_seconds: float
    elapsed_seconds: float  # when the last bag closed
    stopped_early: str | None


def recorded(run_dir: str | Path,
             read: Callable[[Path], dict[str, list[Any]]] = read_bag) -> Recorded:
    """Decode a run's round bags (each by ``read``: read_bag, or a ReadAhead that holds
    some already) into its start and round records."""
    bags = round_bags(run_dir)
    first = read(bags[0])
    info = _one(first, "/diseil/run_info", bags[0])
    check_bag_schema(info, bags[0])
    initial = _one(first, "/diseil/evaluation", bags[0])
    last_report = _one(first, "/diseil/round_report", bags[0])
    initial_shared = last_report.shared_seconds
    rounds: list[RoundRecord] = []
    stopped_early = None
    for path in bags[1:]:
        bag = read(path)
        last_report = _one(bag, "/diseil/round_report", path)
        if last_report.stopped:
            stopped_early = last_report.stop_reason
            continue
        rounds.append(_round(bag, path))
    cfg = run_info_config(info)
    start = RunStart(
        run_id=info.run_id, task=info.task, obs=info.obs, method=info.method, seed=info.seed,
        budget=info.budget, budget_unit=cfg.budget_unit, d0_size=info.d0_size,
        heldout_size=info.heldout_size,
        fairness=Fairness(d0_sha=info.d0_sha, heldout_sha=info.heldout_sha, expert=info.expert,
                          policy=info.policy),
        config=cfg.model_dump(), versions=dict(zip(info.package_names, info.package_versions)))
    return Recorded(start, rounds, initial.success_rate, initial_shared,
                    last_report.run_elapsed_seconds, stopped_early)


def summary_from_run(run_dir: str | Path,
                     read: Callable[[Path], dict[str, list[Any]]] = read_bag) -> RunSummary:
    """The run's summary from its round bags."""
    run = recorded(run_dir, read)
    return run_summary(run.start, run.rounds, run.initial_success_rate,
                       run.initial_shared_seconds, run.elapsed_seconds, run.stopped_early,
                       run_end(run_dir, len(run.rounds),
                               budget_spent_by(run.start, run.rounds).exhausted, run.stopped_early))
