"""A2, uniform-random allocation: one recorded failure drawn uniformly each round."""
from __future__ import annotations

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.replay import FailureReplay
from diseil_ros.core.types import Failure


class UniformRandomFailure(FailureReplay):
    name = "a2-random"

    def choose(self, failures: list[Failure], ctx: RoundContext) -> Failure:
        return failures[int(ctx.rng.integers(len(failures)))]
