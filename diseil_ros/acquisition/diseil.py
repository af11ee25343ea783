"""DISEIL: perceive, partition, prioritize, prescribe (Section 3, Algorithm 1).

The round's screening pool is ``rollouts_per_round`` fresh resets; the failed episodes
are flagged and described (the ``screen`` stage), clustered and prioritised with the
cluster memory (``allocate``), and the prescriber's proposal is accepted only when the
constraint store's checks pass and the current policy does not already solve it
(``prescribe``). Knockouts that change a hyperparameter run this same code.
"""
from __future__ import annotations

import time

from diseil_ros.acquisition.base import (Acquisition, AcquisitionMethod, RoundContext,
                                          no_failure_reason, screen_pools)


class Diseil(AcquisitionMethod):
    def __init__(self, name: str = "diseil") -> None:
        self.name = name

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        timings: dict[str, float] = {}
        failures = screen_pools(ctx, timings)
        if not failures:
            self.stop_reason = no_failure_reason(ctx.rollouts_per_pool)
            return None
        t1 = time.perf_counter()
        allocation = ctx.stages.allocate(ctx.round_index, failures)
        prescription, calls = ctx.stages.prescribe(ctx.round_index, allocation, failures)
        timings["method_seconds"] += time.perf_counter() - t1
        return Acquisition(prescription, failures=failures, allocation=allocation,
                           calls=list(calls), timings=timings)
