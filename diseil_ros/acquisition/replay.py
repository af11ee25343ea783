"""Controls that replay one recorded failure per round (Appendix F): the shared skeleton.

Each round screens the same fresh-reset pools DISEIL does, flags the failures (so every
control hands the expert the same kind of start, the anchored state at t*), and lets a
subclass choose one failure; there is no prescription loop and no constraint check.
"""
from __future__ import annotations

import time
from abc import abstractmethod

import numpy as np

from diseil_ros.acquisition.base import (Acquisition, AcquisitionMethod, RoundContext,
                                          no_failure_reason)
from diseil_ros.acquisition.perceive import screen_for_failures
from diseil_ros.config import RunConfig
from diseil_ros.core.types import Failure


class FailureReplay(AcquisitionMethod):
    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg

    @abstractmethod
    def choose(self, failures: list[Failure], ctx: RoundContext) -> Failure:
        """The failure this round corrects."""

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        timings: dict[str, float] = {}
        failures = screen_for_failures(ctx, self.cfg, timings)
        if not failures:
            self.stop_reason = no_failure_reason(self.cfg.rollouts_per_round)
            return None
        t1 = time.perf_counter()
        chosen = self.choose(failures, ctx)
        record = {
            "n_failures": len(failures), "n_crossed": int(sum(f.crossed for f in failures)),
            "prescription_kind": "SELECT", "prescriber": self.name,
            "cited_episode_ids": [chosen.episode_id],
            "start_config": [float(v) for v in chosen.start_config],
            "anchor_step": chosen.t_star, "rejected": [],
        }
        return Acquisition(np.asarray(chosen.start_config, float), True,
                           np.asarray(chosen.anchor_state, float), record,
                           {**timings, "method_seconds": timings["method_seconds"] + time.perf_counter() - t1})
