"""Partition: failures into modes (eq:kstar).

Descriptors are standardized one dimension at a time; with N >= 4 failures Ward
agglomerative clustering runs for every k in [2, k_max], k_max = max(2, min(6, N-1)),
and the k of highest mean silhouette wins (the smallest such k on a tie). With N < 4
each failure is its own mode, because a silhouette on so few points is not reliable.
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np
from sklearn.cluster import AgglomerativeClustering
from sklearn.metrics import silhouette_score

from diseil_ros.core.types import FailureMode, Partition


def standardize(descriptors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-dimension zero mean, unit variance. A constant dimension maps to 0."""
    x = np.asarray(descriptors, dtype=float)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"descriptors must be an N x d array with N >= 1, got shape {x.shape}")
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    return (x - mean) / scale, mean, scale


def k_max_for(n_failures: int, cap: int = 6) -> int:
    """k_max = max(2, min(cap, N - 1))."""
    return max(2, min(cap, n_failures - 1))


def majority_label(labels: Sequence[str | None]) -> str | None:
    """The most common non-empty label; ties go to the alphabetically first."""
    counts = Counter(label for label in labels if label)
    if not counts:
        return None
    best = max(counts.values())
    return sorted(label for label, count in counts.items() if count == best)[0]


def _ward_labels(x: np.ndarray, k: int) -> np.ndarray:
    labels: np.ndarray = AgglomerativeClustering(n_clusters=k, linkage="ward").fit_predict(x)
    return labels


def _silhouette(x: np.ndarray, labels: np.ndarray) -> float:
    n_labels = len(np.unique(labels))
    if n_labels < 2 or n_labels >= len(x):
        return float("nan")
    return float(silhouette_score(x, labels, metric="euclidean"))


def build_modes(
    labels: np.ndarray,
    descriptors: np.ndarray,
    standardized: np.ndarray,
    peak_losses: np.ndarray,
    root_causes: Sequence[str | None] | None = None,
) -> list[FailureMode]:
    """One FailureMode per distinct label, indexed in order of first appearance."""
    modes: list[FailureMode] = []
    order = list(dict.fromkeys(int(v) for v in labels))
    for index, value in enumerate(order):
        members = [int(i) for i in np.flatnonzero(labels == value)]
        z = standardized[members]
        z_mean = z.mean(axis=0)
        nearest = members[int(np.argmin(np.linalg.norm(z - z_mean, axis=1)))]
        modes.append(
            FailureMode(
                index=index,
                members=members,
                centroid=descriptors[members].mean(axis=0),
                standardized_centroid=z_mean,
                mean_peak_loss=float(np.mean(peak_losses[members])),
                representative=nearest,
                label=majority_label([root_causes[i] for i in members]) if root_causes else None,
            )
        )
    return modes


def partition_failures(
    descriptors: np.ndarray,
    peak_losses: Sequence[float] | np.ndarray,
    root_causes: Sequence[str | None] | None = None,
    *,
    min_to_cluster: int = 4,
    k_cap: int = 6,
    fixed_k: int | None = None,
) -> Partition:
    """Group a round's failures into modes.

    ``fixed_k`` replaces the silhouette sweep with a fixed cluster count (study A11);
    it is clipped to N - 1 so that every mode can still be scored.
    """
    x = np.asarray(descriptors, dtype=float)
    peaks = np.asarray(peak_losses, dtype=float)
    if len(peaks) != len(x):
        raise ValueError(f"{len(x)} descriptors but {len(peaks)} peak losses")
    if root_causes is not None and len(root_causes) != len(x):
        raise ValueError(f"{len(x)} descriptors but {len(root_causes)} root-cause labels")
    z, mean, scale = standardize(x)
    n = len(x)
    if n < min_to_cluster:
        labels = np.arange(n)
        modes = build_modes(labels, x, z, peaks, root_causes)
        return Partition(modes, z, mean, scale, k=n, clustered=False, silhouette=None)

    if fixed_k is not None:
        candidates = [max(2, min(fixed_k, n - 1))]
    else:
        candidates = list(range(2, k_max_for(n, k_cap) + 1))
    scores: dict[int, float] = {}
    best_k, best_score, best_labels = None, -np.inf, None
    for k in candidates:
        labels = _ward_labels(z, k)
        score = _silhouette(z, labels)
        scores[k] = score
        comparable = -1.0 if np.isnan(score) else score
        if best_k is None or comparable > best_score:
            best_k, best_score, best_labels = k, comparable, labels
    assert best_k is not None and best_labels is not None
    modes = build_modes(best_labels, x, z, peaks, root_causes)
    return Partition(
        modes, z, mean, scale, k=len(modes), clustered=True,
        silhouette=scores[best_k], silhouette_by_k=scores,
    )
