"""Recorded episodes read back from a run's bags alone: the flagged failures' and the
demonstrations' step trajectories (``FailureRecord.states``, ``Demonstration.privileged``),
for ``diseil render`` and ``diseil report``."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from diseil_ros.config import RunConfig
from diseil_ros.recording.decode import f64, rows, unpack_actions
from diseil_ros.recording.bags import round_bag_path
from diseil_ros.recording.replay import read_bag, run_info_config


@dataclass
class RecordedEpisode:
    """One recorded trajectory: a flagged failure (``t_star`` set) or a demonstration."""

    kind: str  # "failure" or "demonstration"
    round_index: int
    episode: int  # the failure's episode id; a demonstration's index in its round
    states: np.ndarray  # (T, P) privileged state before each step
    actions: np.ndarray  # (T,) or (T, A)
    losses: np.ndarray | None  # (T,) per-step loss, when recorded
    success: bool
    t_star: int | None = None
    final_state: np.ndarray | None = None  # a failure's privileged state after its last step

    @property
    def length(self) -> int:
        return len(self.states)

    def title(self) -> str:
        if self.kind == "failure":
            return f"round {self.round_index}, failure of episode {self.episode}"
        return (f"round {self.round_index}, demonstration {self.episode}" if self.round_index == 0
                else f"round {self.round_index}, the demonstration")


def failure_episode(msg: Any) -> RecordedEpisode:
    if not len(msg.states):
        raise ValueError(f"the failure of episode {msg.episode_id} (round {msg.round_index}) was "
                         "recorded without its trajectory (a bag written before trajectories "
                         "were recorded)")
    return RecordedEpisode("failure", int(msg.round_index), int(msg.episode_id),
                           rows(msg.states, msg.state_dim),
                           unpack_actions(msg.actions, msg.action_dim), f64(msg.loss_trace),
                           False, int(msg.t_star),
                           f64(msg.final_state) if len(msg.final_state) else None)


def demonstration_episode(msg: Any, index: int) -> RecordedEpisode:
    states = rows(msg.privileged, msg.privileged_dim)
    if not len(states):
        raise ValueError(f"demonstration {index} of round {msg.round_index} carries no states")
    losses = f64(msg.step_loss) if len(getattr(msg, "step_loss", ())) else None
    return RecordedEpisode("demonstration", int(msg.round_index), index, states,
                           unpack_actions(msg.actions, msg.action_dim), losses, bool(msg.success))


class RoundBagReader:
    """One round's bag, decoded once, with its run's config."""

    def __init__(self, run_dir: str | Path, round_index: int,
                 decoded: dict[str, list[Any]] | None = None) -> None:
        """``decoded``: the bag as ``read_bag`` gave it already (not read again)."""
        self.path = round_bag_path(run_dir, round_index)
        if not self.path.is_dir():
            raise FileNotFoundError(f"{run_dir} has no bag for round {round_index} ({self.path})")
        self.round_index = round_index
        self.bag = decoded if decoded is not None else read_bag(self.path)

    @cached_property
    def config(self) -> RunConfig:
        return run_info_config(self.bag["/diseil/run_info"][0])

    def failures(self) -> list[RecordedEpisode]:
        return [failure_episode(m) for m in self.bag.get("/diseil/failures", [])]

    def failure(self, episode_id: int) -> RecordedEpisode:
        for msg in self.bag.get("/diseil/failures", []):
            if msg.episode_id == episode_id:
                return failure_episode(msg)
        known = sorted(int(m.episode_id) for m in self.bag.get("/diseil/failures", []))
        raise ValueError(f"round {self.round_index} flagged no failure of episode {episode_id}; "
                         f"its failures are of episodes {known or 'none'}")

    def demonstrations(self) -> list[Any]:
        topic = "/diseil/d0_demonstrations" if self.round_index == 0 else "/diseil/demonstration"
        return self.bag.get(topic, [])

    def demonstration(self, index: int = 0) -> RecordedEpisode:
        demos = self.demonstrations()
        if not 0 <= index < len(demos):
            raise ValueError(f"round {self.round_index} holds {len(demos)} demonstration(s); "
                             f"there is no demonstration {index}")
        return demonstration_episode(demos[index], index)
