"""The context set S handed to the prescriber (eq:context).

S starts with rep(C_tgt) and the member of highest peak loss, then grows by
farthest-point sampling in standardized descriptor space until |S| = min(kappa, |C_tgt|).
"""
from __future__ import annotations

import numpy as np

from diseil_ros.core.types import FailureMode


def context_set(mode: FailureMode, standardized: np.ndarray, peak_losses: np.ndarray,
                kappa: int = 3) -> list[int]:
    """Failure indices of S, in the order they were added.

    Ties (equal peak loss, equal distances) go to the lower failure index.
    """
    if kappa < 1:
        raise ValueError(f"the context-set cap kappa must be >= 1, got {kappa}")
    members = sorted(mode.members)
    target_size = min(kappa, len(members))
    chosen = [mode.representative]
    if len(chosen) < target_size:
        peaks = np.asarray(peak_losses, float)
        worst = max(members, key=lambda i: (peaks[i], -i))
        if worst not in chosen:
            chosen.append(worst)
    while len(chosen) < target_size:
        rest = [i for i in members if i not in chosen]
        def spread(i: int) -> float:
            return float(min(np.linalg.norm(standardized[i] - standardized[j]) for j in chosen))
        chosen.append(max(rest, key=lambda i: (spread(i), -i)))
    return chosen
