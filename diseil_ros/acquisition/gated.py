"""The query-gated DAgger family on one skeleton (Appendix C).

Roll the current policy out from fresh resets, read a scalar signal at every step, and
hand control to the expert at the first step where the gate fires; the expert's trajectory
from that state to the end of the episode is the round's one demonstration. The episodes
of a pool are taken in reset order, as a sequential DAgger run would meet them, so the
first episode whose gate fires is the one queried. If no gate fires in ``max_pools`` pools
the policy is confident everywhere it was tried and the run stops early (recorded).
"""
from __future__ import annotations

import time
from abc import abstractmethod

import numpy as np

from diseil_ros.acquisition.base import (SCREENING_POOLS, Acquisition, AcquisitionMethod,
                                          RoundContext)
from diseil_ros.config import RunConfig
from diseil_ros.runner.rollout import batch_actions


class GatedDAgger(AcquisitionMethod):
    max_pools = SCREENING_POOLS

    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg

    @abstractmethod
    def prepare(self, ctx: RoundContext) -> None:
        """Fit the gate's models on D and calibrate its thresholds (once per round)."""

    @abstractmethod
    def gate(self, ctx: RoundContext, observations: np.ndarray, actions: np.ndarray,
             losses: np.ndarray, episodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(fires (B,) bool, signal (B,) float) for the learner's actions at B states, given
        the policy's per-step loss of those actions and which episodes (pool indices) the B
        states belong to (a gate with a patience window keeps per-episode history)."""

    def start_pool(self, batch: int) -> None:
        """Hook called before each pool's rollout (per-episode gate state resets here)."""

    def observe_pool(self, ctx: RoundContext, observations: list[list[np.ndarray]],
                     actions: list[list[np.ndarray]], success: np.ndarray) -> None:
        """Hook for gates that learn from the states the learner visits (ThriftyDAgger)."""

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        t0 = time.perf_counter()
        self.prepare(ctx)
        t_prepare = time.perf_counter() - t0
        for pool in range(self.max_pools):
            configs = ctx.sample_resets(self.cfg.rollouts_per_round)
            query = self._gated_rollout(ctx, configs)
            if query is not None:
                episode, step, anchor, signal, fired_in = query
                record = {
                    "n_failures": None, "prescription_kind": "QUERY", "prescriber": self.name,
                    "cited_episode_ids": [episode], "start_config": [float(v) for v in configs[episode]],
                    "anchor_step": step, "gate_signal": signal, "pools": pool + 1,
                    "queried_episodes": fired_in, "rejected": [],
                }
                return Acquisition(configs[episode], True, anchor, record,
                                   {"method_seconds": t_prepare,
                                    "rollout_seconds": time.perf_counter() - t0 - t_prepare})
        self.stop_reason = f"no query in {self.max_pools} pools of {self.cfg.rollouts_per_round}"
        return None

    def _gated_rollout(self, ctx: RoundContext, configs: np.ndarray):
        task, policy = ctx.task, ctx.policy
        state = task.reset(configs)
        b = state.batch
        first: dict[int, tuple[int, np.ndarray, float]] = {}
        seen: list[list[np.ndarray]] = [[] for _ in range(b)]
        taken: list[list[np.ndarray]] = [[] for _ in range(b)]
        self.start_pool(b)
        while not state.done.all():
            live = np.flatnonzero(~state.done)
            obs = task.observe(state, ctx.obs_kind)[live]
            acts, losses = policy.act(obs)
            fires, signal = self.gate(ctx, obs, acts, losses, live)
            anchor = task.anchor(state)
            for j, i in enumerate(live):
                seen[i].append(obs[j])
                taken[i].append(acts[j])
                if fires[j] and i not in first:
                    first[i] = (int(state.t[i]), anchor[i], float(signal[j]))
            state = task.step(state, batch_actions(task, b, live, acts))
        self.observe_pool(ctx, seen, taken, state.success.copy())
        if not first:
            return None
        episode = min(first)
        step, anchor, signal = first[episode]
        return episode, step, anchor, signal, len(first)
