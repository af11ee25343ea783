"""Controls that replay one recorded failure per round (Appendix F): the shared skeleton.

Each round screens the same fresh-reset pool DISEIL does, flags the failures (so every
control hands the expert the same kind of start, the anchored state at t*), and lets a
subclass choose one failure; there is no prescription loop and no constraint check.
"""
from __future__ import annotations

import time
from abc import abstractmethod

import numpy as np

from diseil_ros.acquisition.base import Acquisition, AcquisitionMethod, RoundContext
from diseil_ros.acquisition.perceive import perceive
from diseil_ros.config import RunConfig
from diseil_ros.core.types import Failure
from diseil_ros.runner.rollout import rollout_configs


class FailureReplay(AcquisitionMethod):
    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg

    @abstractmethod
    def choose(self, failures: list[Failure], ctx: RoundContext) -> Failure:
        """The failure this round corrects."""

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        t0 = time.perf_counter()
        configs = ctx.sample_resets(self.cfg.rollouts_per_round)
        episodes = rollout_configs(ctx.task, ctx.policy, ctx.obs_kind, configs)
        t1 = time.perf_counter()
        failures = perceive(ctx.task, episodes, ctx.eta, self.cfg.flag.run_length)
        if not failures:
            return None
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
                           {"rollout_seconds": t1 - t0, "method_seconds": time.perf_counter() - t1})
