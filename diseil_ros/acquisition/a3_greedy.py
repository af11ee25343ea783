"""A3, greedy worst-loss: the failure of highest peak per-step loss (no modes, no memory)."""
from __future__ import annotations

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.replay import FailureReplay
from diseil_ros.core.types import Failure


class GreedyWorstLoss(FailureReplay):
    name = "a3-greedy"

    def choose(self, failures: list[Failure], ctx: RoundContext) -> Failure:
        return max(failures, key=lambda f: (f.peak_loss, -f.episode_id))
