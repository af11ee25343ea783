"""The context set S handed to the prescriber (eq:context), and its A9 / A12 variants.

S starts with rep(C_tgt) and the member of highest peak loss, then grows by
farthest-point sampling in standardized descriptor space until |S| = min(kappa, |C_tgt|).
The variants drop one of the three rules (A9), draw S at random from the target mode (A9's
reference control), or take the plain top-kappa by peak loss (A12).
"""
from __future__ import annotations

from typing import Literal, get_args

import numpy as np

from diseil_ros.core.types import FailureMode

ContextRule = Literal["full", "no_representative", "no_worst", "no_diversity", "random",
                      "top_peak"]
CONTEXT_RULES: tuple[str, ...] = get_args(ContextRule)


def context_set(mode: FailureMode, standardized: np.ndarray, peak_losses: np.ndarray,
                kappa: int = 3, rule: ContextRule = "full",
                rng: np.random.Generator | None = None) -> list[int]:
    """Failure indices of S, in the order they were added.

    Ties (equal peak loss, equal distances) go to the lower failure index. Without the
    diversity fill (``no_diversity``), S is completed by descending peak loss; ``random``
    needs ``rng``.
    """
    if kappa < 1:
        raise ValueError(f"the context-set cap kappa must be >= 1, got {kappa}")
    if rule not in CONTEXT_RULES:
        raise ValueError(f"unknown context rule {rule!r}; use one of {CONTEXT_RULES}")
    members = sorted(mode.members)
    target_size = min(kappa, len(members))
    peaks = np.asarray(peak_losses, float)
    by_peak = sorted(members, key=lambda i: (-peaks[i], i))
    if rule == "top_peak":
        return by_peak[:target_size]
    if rule == "random":
        if rng is None:
            raise ValueError("the random context rule needs a generator")
        return [int(i) for i in rng.choice(members, size=target_size, replace=False)]
    chosen: list[int] = []
    if rule != "no_representative":
        chosen.append(mode.representative)
    if rule != "no_worst" and len(chosen) < target_size and by_peak[0] not in chosen:
        chosen.append(by_peak[0])
    if rule == "no_diversity":
        return chosen + [i for i in by_peak if i not in chosen][:target_size - len(chosen)]
    if not chosen:  # neither seed rule: start the fill from the lowest index
        chosen.append(members[0])
    while len(chosen) < target_size:
        rest = [i for i in members if i not in chosen]
        def spread(i: int) -> float:
            return float(min(np.linalg.norm(standardized[i] - standardized[j]) for j in chosen))
        chosen.append(max(rest, key=lambda i: (spread(i), -i)))
    return chosen
