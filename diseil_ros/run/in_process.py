"""``diseil run --in-process --out DIR``: Algorithm 1 in this process (no node graph, no
DDS), every round recorded to the same bags a graph run writes, so that ``diseil replay``
and ``diseil run --resume`` read it like any other run. rclpy is imported for its message
types and serializer only; no context is initialised."""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, cast

import numpy as np

from diseil_ros.acquisition.base import Acquisition
from diseil_ros.config import RunConfig
from diseil_ros.core.records import Checkpoint, RoundRecord, RunStart
from diseil_ros.core.types import Start
from diseil_ros.recording.encode import (demonstration_msg, f32_field, failure_msg, mode_set_msg,
                                      reasoning_call_msg)
from diseil_ros.recording.round_recorder import RoundRecorder, evaluation_msg
from diseil_ros.recording.replay import read_bag
from diseil_ros.recording.resume import RecordedRun
from diseil_ros.run.drive import drive_run
from diseil_ros.run.folder import Manifest
from diseil_ros.reasoning.client import CallRecord
from diseil_ros.recording.decode import trajectory
from diseil_ros.runner.in_process import InProcess
from diseil_ros.tasks.base import ExpertTrajectory


class RecordedInProcess:
    """``runner.in_process.InProcess``, with each round written to its bag as the graph's
    coordinator writes it (``recording.round_recorder``)."""

    def __init__(self, cfg: RunConfig, out: Path) -> None:
        self.inner = InProcess(cfg)
        self.task, self.stages = self.inner.task, self.inner.stages
        self.recorder = RoundRecorder(cfg, out)
        self.demo_msgs: dict[int, Any] = {}  # id(trajectory) -> its Demonstration, until recorded
        self.read_bag = read_bag

    def resume(self, run: RecordedRun) -> list[ExpertTrajectory]:
        self.recorder.resume(run)
        return [trajectory(d) for d in run.decoded_demos]

    def end_rounds(self) -> None:
        pass  # nothing runs beside this process

    @property
    def round_in_progress(self) -> int:
        return self.recorder.round_in_progress

    def demonstrate(self, round_index: int, start: Start,
                    max_steps: int | None = None) -> ExpertTrajectory:
        demo = self.inner.demonstrate(round_index, start, max_steps)
        self.demo_msgs[id(demo)] = demonstration_msg(demo, round_index, start)
        return demo

    def label_states(self, round_index: int, states: np.ndarray) -> ExpertTrajectory:
        demo = self.inner.label_states(round_index, states)
        first = self.task.restore(states[:1])  # the start a graph run records for labels
        begin = Start(self.task.configs_of(first)[0], np.asarray(states[0], float), int(first.t[0]))
        self.demo_msgs[id(demo)] = demonstration_msg(demo, round_index, begin)
        return demo

    def visited_states(self, demo: ExpertTrajectory) -> np.ndarray:
        return self.inner.visited_states(demo)

    def goodness(self, demo: ExpertTrajectory) -> float:
        losses = self.inner.step_losses(demo)
        self.demo_msgs[id(demo)].step_loss = f32_field(losses)  # recorded with it
        return float(np.mean(losses))

    def fit(self, seed: int, demos: list[ExpertTrajectory],
            new_dataset: bool = False) -> tuple[float, float]:
        return self.inner.fit(seed, demos, new_dataset)

    def evaluate(self, round_index: int, configs: np.ndarray) -> float:
        return self.inner.evaluate(round_index, configs)

    def record_start(self, start: RunStart, d0: list[ExpertTrajectory], expert_seconds: float,
                     fit_seconds: float, shared_seconds: float, checkpoint: Checkpoint,
                     elapsed: float) -> None:
        self.recorder.start(start, [self.demo_msgs.pop(id(d)) for d in d0],
                            evaluation_msg(0, self.inner.successes), expert_seconds,
                            fit_seconds, shared_seconds, checkpoint, elapsed)

    def record_round(self, record: RoundRecord, acquisition: Acquisition, demo: ExpertTrajectory,
                     checkpoint: Checkpoint, elapsed: float) -> None:
        r, failures = record.round, acquisition.failures or []
        mode_set = (mode_set_msg(acquisition.allocation, failures, r)
                    if acquisition.allocation is not None else None)
        self.recorder.round(record, acquisition, [failure_msg(f, r, record.eta) for f in failures],
                            mode_set, [reasoning_call_msg(cast(CallRecord, c), r) for c in acquisition.calls],
                            self.demo_msgs.pop(id(demo)), evaluation_msg(r, self.inner.successes),
                            checkpoint, elapsed)
        self.demo_msgs.clear()  # answers of lost attempts, never recorded

    def record_stop(self, round_index: int, demonstrations_used: int, eta: float,
                    reason: str, elapsed: float) -> None:
        self.recorder.stop(round_index, demonstrations_used, eta, reason, elapsed)


def run_in_process_recorded(cfg: RunConfig, out: Path, *, resume: bool = False,
                            progress: bool = True) -> dict[str, Any]:
    """Run (or, with ``resume``, continue) Algorithm 1 in this process into ``out``; the
    summary, read back from the bags."""
    @contextmanager
    def open_backend(cfg: RunConfig, manifest: Manifest) -> Iterator[RecordedInProcess]:
        yield RecordedInProcess(cfg, Path(out))

    return drive_run(cfg, out, open_backend, started_by="in-process", resume=resume,
                     progress=progress)
