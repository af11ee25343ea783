"""What D already demonstrates: phi of every state a demonstration in D visited (D0
included), so a prescriber can ask how far a start lies from anything demonstrated."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class CoverageRecord:
    """(M, d) descriptors of the states D's demonstrations visited."""

    descriptors: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def add(self, rows: np.ndarray) -> None:
        rows = np.atleast_2d(np.asarray(rows, float))
        if rows.size == 0:
            return
        if not np.all(np.isfinite(rows)):
            raise ValueError("a coverage row holds a non-finite descriptor")
        if self.descriptors.size and rows.shape[1] != self.descriptors.shape[1]:
            raise ValueError(f"coverage rows have {self.descriptors.shape[1]} values, "
                             f"got {rows.shape[1]}")
        self.descriptors = rows.copy() if not self.descriptors.size else \
            np.concatenate([self.descriptors, rows])

    def __len__(self) -> int:
        return len(self.descriptors)

    def gaps(self, points: np.ndarray, mean: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """Distance from each standardized point (n, d) to the nearest demonstrated state,
        standardized with the same ``mean`` and ``scale``; inf with an empty record."""
        points = np.atleast_2d(np.asarray(points, float))
        if not len(self):
            return np.full(len(points), np.inf)
        covered = (self.descriptors - mean) / scale
        distances: np.ndarray = np.sqrt(((points[:, None, :] - covered[None, :, :]) ** 2)
                                        .sum(axis=2)).min(axis=1)
        return distances
