"""The query-gated DAgger family as an acquisition method (Appendix C).

Roll the current policy out from fresh resets with the method's gate watching every step
(``watch.GateWatch``, where the policy lives), and hand control to the expert at the first
step where the gate fires; the expert's trajectory from that state to the end of the
episode is the round's one demonstration. If no gate fires in ``SCREENING_POOLS`` pools
the policy is confident everywhere it was tried and the run stops early (recorded).
"""
from __future__ import annotations

import time

from diseil_ros.acquisition.base import (SCREENING_POOLS, Acquisition, AcquisitionMethod,
                                          RoundContext, StageSeconds)
from diseil_ros.core.prescribe import Kind, Prescription
from diseil_ros.core.records import Query
from diseil_ros.core.types import Start


class GatedQuery(AcquisitionMethod):
    def __init__(self, name: str) -> None:
        self.name = name

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        t0 = time.perf_counter()
        ctx.stages.prepare_watch(ctx.round_index, ctx.fit_seed)
        t_prepare = time.perf_counter() - t0
        for pool in range(SCREENING_POOLS):
            configs = ctx.sample_resets(ctx.rollouts_per_pool)
            found = ctx.stages.watched_rollout(ctx.round_index, pool, configs)
            if found.found:
                start = Start(configs[found.episode], found.states[0], found.step)
                return Acquisition(
                    Prescription(Kind.QUERY, (found.episode,), start, self.name),
                    query=Query(found.signal, pool + 1, found.candidates, found.n_failed,
                                      found.step, found.episode_failed),
                    timings=StageSeconds(rollout_seconds=time.perf_counter() - t0 - t_prepare,
                                         method_seconds=t_prepare))
        self.stop_reason = f"no query in {SCREENING_POOLS} pools of {ctx.rollouts_per_pool}"
        return None
