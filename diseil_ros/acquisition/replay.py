"""Controls that replay one recorded failure per round (Appendix F): the shared skeleton.

Each round screens the same fresh-reset pools DISEIL does, flags the failures (so every
control hands the expert the same kind of start, the anchored state at t*), and lets a
subclass choose one failure; there is no prescription loop and no constraint check.
"""
from __future__ import annotations

from abc import abstractmethod

from diseil_ros.acquisition.base import Acquisition, RoundContext, ScreeningMethod, Screened
from diseil_ros.config import RunConfig
from diseil_ros.core.prescribe import Kind, Prescription
from diseil_ros.core.types import Failure, Start


class FailureReplay(ScreeningMethod):
    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg

    @abstractmethod
    def choose(self, failures: list[Failure], ctx: RoundContext) -> Failure:
        """The failure this round corrects."""

    def decide(self, ctx: RoundContext, screened: Screened) -> Acquisition:
        chosen = self.choose(screened.failures, ctx)
        prescription = Prescription(Kind.SELECT, (chosen.episode_id,), Start.at(chosen), self.name)
        return Acquisition(prescription, failures=screened.failures)
