"""Controls that replay one recorded failure per round (Appendix F): the shared skeleton.

Each round screens the same fresh-reset pools DISEIL does, flags the failures (so every
control hands the expert the same kind of start, the anchored state at t*), and lets a
subclass choose one failure; there is no prescription loop and no constraint check.
"""
from __future__ import annotations

import time
from abc import abstractmethod

from diseil_ros.acquisition.base import (Acquisition, AcquisitionMethod, RoundContext,
                                          no_failure_reason, screen_pools)
from diseil_ros.config import RunConfig
from diseil_ros.core.prescribe import Kind, Prescription
from diseil_ros.core.types import Failure, Start


class FailureReplay(AcquisitionMethod):
    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg

    @abstractmethod
    def choose(self, failures: list[Failure], ctx: RoundContext) -> Failure:
        """The failure this round corrects."""

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        timings: dict[str, float] = {}
        failures = screen_pools(ctx, timings)
        if not failures:
            self.stop_reason = no_failure_reason(ctx.rollouts_per_pool)
            return None
        t1 = time.perf_counter()
        chosen = self.choose(failures, ctx)
        prescription = Prescription(Kind.SELECT, (chosen.episode_id,), Start.at(chosen), self.name)
        timings["method_seconds"] += time.perf_counter() - t1
        return Acquisition(prescription, failures=failures, timings=timings)
