"""DISEIL: perceive, partition, prioritize, prescribe (Section 3, Algorithm 1).

The round's screening pool is ``rollouts_per_round`` fresh resets; the failed episodes
are flagged and described (the ``screen`` stage), clustered and prioritised with the
cluster memory (``allocate``), and the prescriber's proposal is accepted only when the
constraint store's checks pass and the current policy does not already solve it
(``prescribe``). Knockouts that change a hyperparameter run this same code.
"""
from __future__ import annotations

from diseil_ros.acquisition.base import Acquisition, RoundContext, ScreeningMethod, Screened


class Diseil(ScreeningMethod):
    def __init__(self, name: str = "diseil") -> None:
        self.name = name

    def decide(self, ctx: RoundContext, screened: Screened) -> Acquisition:
        allocated = ctx.stages.allocate(ctx.round_index, screened, ctx.memory)
        prescribed = ctx.stages.prescribe(ctx.round_index, allocated, screened, ctx.coverage)
        return Acquisition(prescribed.prescription, failures=screened.failures,
                           allocation=allocated.allocation, calls=list(prescribed.calls),
                           sent=allocated.sent | prescribed.sent)
