"""Hand-built modes and partitions for the prioritisation and prescription tests."""
from __future__ import annotations

import numpy as np

from diseil_ros.core.types import Failure, FailureMode, Partition


def mode(index: int, members: list[int], centroid, peak: float, rep: int | None = None) -> FailureMode:
    c = np.asarray(centroid, float)
    return FailureMode(index=index, members=members, centroid=c, standardized_centroid=c,
                       mean_peak_loss=peak, representative=members[0] if rep is None else rep)


def partition(modes: list[FailureMode], standardized=None, dim: int = 1) -> Partition:
    n = sum(m.size for m in modes)
    z = np.zeros((n, dim)) if standardized is None else np.asarray(standardized, float)
    return Partition(modes, z, mean=np.zeros(dim), scale=np.ones(dim), k=len(modes),
                     clustered=True, silhouette=0.5)


def failure(episode_id: int, descriptor, peak: float = 1.0, t_star: int = 2,
            config=(0, 0, 4, 4, 1, 1, 2, 2, 3, 3)) -> Failure:
    trace = np.array([0.0, 0.1, peak, 0.2])
    return Failure(episode_id=episode_id, start_config=np.asarray(config, float),
                   loss_trace=trace, t_star=t_star, crossed=True,
                   anchor_state=np.array([float(episode_id)]),
                   descriptor=np.asarray(descriptor, float), episode_length=len(trace))
