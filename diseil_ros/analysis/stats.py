"""The paper's analysis statistics: the mean silhouette of a partition (A13, and the k choice
of eq:kstar; scikit-learn's), cluster purity against labels (A13), and Pearson's r with a
Fisher-z confidence interval (confidence against improvement; scipy's)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from diseil_ros.core.causes import Purity, purity

__all__ = ["Correlation", "Purity", "pca_2d", "pearson", "purity", "silhouette"]


def silhouette(points: np.ndarray, labels: Sequence[int]) -> float:
    """Mean silhouette (Rousseeuw 1987) over every point, Euclidean distance, by
    scikit-learn: s = (b - a) / max(a, b), and 0 for a point alone in its cluster. Needs
    2 <= k <= n - 1 clusters."""
    from sklearn.metrics import silhouette_score

    x = np.asarray(points, float)
    lab = np.asarray(labels)
    clusters = np.unique(lab)
    if not 2 <= len(clusters) <= len(x) - 1:
        raise ValueError(f"a silhouette needs 2 to n-1 clusters; got {len(clusters)} for n={len(x)}")
    return float(silhouette_score(x, lab, metric="euclidean"))


@dataclass(frozen=True)
class Correlation:
    r: float
    low: float  # the confidence interval on r (Fisher z, normal approximation)
    high: float
    n: int


def pearson(x: Sequence[float], y: Sequence[float], level: float = 0.95) -> Correlation | None:
    """Pearson's r with its ``level`` confidence interval from Fisher's z = atanh(r), whose
    standard error is 1 / sqrt(n - 3) (scipy's ``pearsonr``). None for fewer than 4 pairs or
    a constant series."""
    from scipy.stats import pearsonr

    a, b = np.asarray(x, float), np.asarray(y, float)
    if len(a) != len(b):
        raise ValueError(f"{len(a)} x values against {len(b)} y values")
    n = len(a)
    if n < 4 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    result = pearsonr(a, b)
    interval = result.confidence_interval(confidence_level=level)
    return Correlation(float(result.statistic), float(interval.low), float(interval.high), n)


def pca_2d(points: np.ndarray) -> np.ndarray:
    """(N, 2) projection of (N, d) points on their first two principal axes (zeros padding
    when d < 2 or the points span less); signs fixed so the largest loading is positive."""
    x = np.asarray(points, float)
    out = np.zeros((len(x), 2))
    if len(x) < 2:
        return out
    centred = x - x.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    for j in range(min(2, len(vt))):
        axis = vt[j] * np.sign(vt[j][np.argmax(np.abs(vt[j]))])
        out[:, j] = centred @ axis
    return out
