"""``diseil run --in-process --out DIR``: Algorithm 1 in this process (no node graph, no
DDS), every round recorded to the same bags a graph run writes, so that ``diseil replay``
and ``diseil run --resume`` read it like any other run. rclpy is imported for its message
types and serializer only; no context is initialised."""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from diseil_ros.acquisition.base import Acquisition
from diseil_ros.config import RunConfig
from diseil_ros.core.records import Checkpoint, HeldOut, RoundRecord, RunStart, RunSummary
from diseil_ros.core.types import Start
from diseil_ros.msg import Demonstration
from diseil_ros.recording.encode import demonstration_msg, f32_field
from diseil_ros.recording.round_recorder import RoundRecorder
from diseil_ros.recording.replay import read_bag
from diseil_ros.recording.resume import RecordedRun
from diseil_ros.run.drive import drive_run
from diseil_ros.run.folder import Manifest
from diseil_ros.recording.decode import trajectory
from diseil_ros.runner.in_process import InProcess
from diseil_ros.tasks.base import ExpertTrajectory


@dataclass
class RecordedDemo(ExpertTrajectory):
    """An in-process demonstration, with the Demonstration message its round's bag records
    (the message the graph's expert relay would have sent for it)."""

    message: Demonstration = field(kw_only=True)

    @classmethod
    def of(cls, demo: ExpertTrajectory, message: Demonstration) -> RecordedDemo:
        return cls(**{f.name: getattr(demo, f.name) for f in fields(demo)}, message=message)


class RecordedInProcess:
    """``runner.in_process.InProcess``, with each round written to its bag as the graph's
    coordinator writes it (``recording.round_recorder``)."""

    def __init__(self, cfg: RunConfig, out: Path) -> None:
        self.inner = InProcess(cfg)
        self.task, self.stages = self.inner.task, self.inner.stages
        self.recorder = RoundRecorder(cfg, out)
        self.read_bag = read_bag

    def resume(self, run: RecordedRun) -> list[RecordedDemo]:
        self.recorder.resume(run)
        return [RecordedDemo.of(trajectory(decoded), message)
                for decoded, message in zip(run.decoded_demos, run.demonstrations())]

    def end_rounds(self) -> None:
        pass  # nothing runs beside this process

    @property
    def round_in_progress(self) -> int:
        return self.recorder.round_in_progress

    def demonstrate(self, round_index: int, start: Start,
                    max_steps: int | None = None) -> RecordedDemo:
        demo = self.inner.demonstrate(round_index, start, max_steps)
        return RecordedDemo.of(demo, demonstration_msg(demo, round_index, start))

    def label_states(self, round_index: int, states: np.ndarray) -> RecordedDemo:
        demo = self.inner.label_states(round_index, states)
        first = self.task.restore(states[:1])  # the start a graph run records for labels
        begin = Start(self.task.configs_of(first)[0], np.asarray(states[0], float), int(first.t[0]))
        return RecordedDemo.of(demo, demonstration_msg(demo, round_index, begin))

    def visited_states(self, demo: RecordedDemo) -> np.ndarray:
        return self.inner.visited_states(demo)

    def goodness(self, demo: RecordedDemo) -> float:
        losses = self.inner.step_losses(demo)
        demo.message.step_loss = f32_field(losses)  # recorded with it
        return float(np.mean(losses))

    def fit(self, seed: int, demos: list[RecordedDemo],
            new_dataset: bool = False) -> tuple[float, float]:
        trajectories: list[ExpertTrajectory] = list(demos)
        return self.inner.fit(seed, trajectories, new_dataset)

    def evaluate(self, round_index: int, configs: np.ndarray) -> HeldOut:
        return self.inner.evaluate(round_index, configs)

    def record_start(self, start: RunStart, d0: list[RecordedDemo], heldout: HeldOut,
                     expert_seconds: float, fit_seconds: float, shared_seconds: float,
                     checkpoint: Checkpoint, elapsed: float) -> None:
        self.recorder.start(start, [d.message for d in d0], heldout, expert_seconds,
                            fit_seconds, shared_seconds, checkpoint, elapsed)

    def record_round(self, record: RoundRecord, acquisition: Acquisition, demo: RecordedDemo,
                     heldout: HeldOut, checkpoint: Checkpoint, elapsed: float) -> None:
        self.recorder.round(record, acquisition, demo.message, heldout, checkpoint, elapsed)

    def record_stop(self, round_index: int, demonstrations_used: int, eta: float,
                    reason: str, elapsed: float) -> None:
        self.recorder.stop(round_index, demonstrations_used, eta, reason, elapsed)


def run_in_process_recorded(cfg: RunConfig, out: Path, *, resume: bool = False,
                            progress: bool = True) -> RunSummary:
    """Run (or, with ``resume``, continue) Algorithm 1 in this process into ``out``; the
    summary, read back from the bags."""
    @contextmanager
    def open_backend(cfg: RunConfig, manifest: Manifest) -> Iterator[RecordedInProcess]:
        yield RecordedInProcess(cfg, Path(out))

    return drive_run(cfg, out, open_backend, started_by="in-process", resume=resume,
                     progress=progress)
