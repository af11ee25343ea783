"""The paper's analysis statistics, in plain numpy: the mean silhouette of a partition
(A13, and the k choice of eq:kstar), cluster purity against labels (A13), and Pearson's r
with a Fisher-z confidence interval (confidence against improvement)."""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from diseil_ros.core.causes import Purity, purity

__all__ = ["Correlation", "Purity", "pca_2d", "pearson", "purity", "silhouette"]


def silhouette(points: np.ndarray, labels: Sequence[int]) -> float:
    """Mean silhouette (Rousseeuw 1987) over every point, Euclidean distance: for point i,
    a = its mean distance to the other members of its cluster, b = the smallest mean
    distance to another cluster's members, s = (b - a) / max(a, b); s = 0 for a point
    alone in its cluster (scikit-learn's convention). Needs 2 <= k <= n - 1 clusters."""
    x = np.asarray(points, float)
    lab = np.asarray(labels)
    clusters = np.unique(lab)
    if not 2 <= len(clusters) <= len(x) - 1:
        raise ValueError(f"a silhouette needs 2 to n-1 clusters; got {len(clusters)} for n={len(x)}")
    dist = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    scores = np.zeros(len(x))
    for i in range(len(x)):
        own = lab == lab[i]
        if own.sum() == 1:
            continue
        a = dist[i, own].sum() / (own.sum() - 1)
        b = min(dist[i, lab == c].mean() for c in clusters if c != lab[i])
        scores[i] = (b - a) / max(a, b) if max(a, b) > 0 else 0.0
    return float(scores.mean())


@dataclass(frozen=True)
class Correlation:
    r: float
    low: float  # the confidence interval on r (Fisher z, normal approximation)
    high: float
    n: int


def pearson(x: Sequence[float], y: Sequence[float], level: float = 0.95) -> Correlation | None:
    """Pearson's r with its ``level`` confidence interval from Fisher's z = atanh(r), whose
    standard error is 1 / sqrt(n - 3). None for fewer than 4 pairs or a constant series."""
    a, b = np.asarray(x, float), np.asarray(y, float)
    if len(a) != len(b):
        raise ValueError(f"{len(a)} x values against {len(b)} y values")
    n = len(a)
    if n < 4 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    da, db = a - a.mean(), b - b.mean()
    r = float(np.clip((da @ db) / math.sqrt((da @ da) * (db @ db)), -1.0, 1.0))
    z, se = math.atanh(min(max(r, -0.999999), 0.999999)), 1 / math.sqrt(n - 3)
    quantile = _normal_quantile(0.5 + level / 2)
    return Correlation(r, math.tanh(z - quantile * se), math.tanh(z + quantile * se), n)


def _normal_quantile(p: float) -> float:
    """The standard normal's quantile, by bisection on erf (exact to 1e-12)."""
    lo, hi = -10.0, 10.0
    for _ in range(100):
        mid = (lo + hi) / 2
        if 0.5 * (1 + math.erf(mid / math.sqrt(2))) < p:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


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
