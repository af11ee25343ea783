"""A8, the deterministic fallback rule promoted to the whole method.

Every round: the failure nearest the centroid of the round's failures (standardized
descriptor space) among those not yet corrected, where a failure counts as corrected when
it lies within one standardized unit of a failure demonstrated in an earlier round; when
every failure is, the nearest one is taken. No partition, no severity, no memory weight.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.replay import FailureReplay
from diseil_ros.config import RunConfig
from diseil_ros.core.partition import standardize
from diseil_ros.core.types import Failure

CORRECTED_RADIUS = 1.0


class FallbackRuleOnly(FailureReplay):
    name = "a8-fallback"

    def __init__(self, cfg: RunConfig) -> None:
        super().__init__(cfg)
        self.corrected: list[np.ndarray] = []

    def choose(self, failures: list[Failure], ctx: RoundContext) -> Failure:
        z, mean, scale = standardize(np.stack([f.descriptor for f in failures]))
        distance = np.linalg.norm(z - z.mean(axis=0), axis=1)
        done = [(c - mean) / scale for c in self.corrected]
        untried = [i for i in range(len(failures))
                   if all(np.linalg.norm(z[i] - d) > CORRECTED_RADIUS for d in done)]
        pool = untried or list(range(len(failures)))
        chosen = failures[min(pool, key=lambda i: (distance[i], i))]
        self.corrected.append(np.asarray(chosen.descriptor, float))
        return chosen

    def state(self) -> np.ndarray:
        """The descriptors of the failures corrected so far, one row each."""
        return np.stack(self.corrected) if self.corrected else np.zeros((0, 0))

    def restore(self, rows: np.ndarray) -> None:
        self.corrected = [np.asarray(r, float) for r in rows]
