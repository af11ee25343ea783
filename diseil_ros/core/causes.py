"""Failure causes against the partition: A13's purity, its chance level, and the counts
a round records, for labels from the task's ground truth (``Task.failure_cause``) or the
reasoning stack.

Purity (the paper's A13) is the mean over clusters of the dominant label's share. It is 1
for any partition into singletons and rises as clusters shrink, so a round's purity is
read against its chance level: the mean purity of the same cluster sizes with the labels
shuffled among the failures (a fixed number of permutations from a fixed seed, so a
round's record is reproducible).
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

CHANCE_PERMUTATIONS = 200
CHANCE_SEED = 0


@dataclass(frozen=True)
class Purity:
    purity: float  # mean over clusters of the dominant label's share of the cluster
    causes: float  # mean number of distinct labels per cluster
    clusters: int  # clusters that had labels


def purity(clusters: Sequence[Sequence[str | None]]) -> Purity | None:
    """A13's purity: each cluster is its members' labels (None: unlabelled, left out); the
    mean over labelled clusters of the dominant label's share, and of the number of distinct
    labels. None when no cluster has a label."""
    shares, causes = [], []
    for members in clusters:
        labels = [m for m in members if m]
        if not labels:
            continue
        counts = Counter(labels)
        shares.append(max(counts.values()) / len(labels))
        causes.append(len(counts))
    if not shares:
        return None
    return Purity(float(np.mean(shares)), float(np.mean(causes)), len(shares))


def chance_purity(clusters: Sequence[Sequence[str | None]],
                  permutations: int = CHANCE_PERMUTATIONS, seed: int = CHANCE_SEED) -> float | None:
    """The expected purity of these cluster sizes when the labels are dealt at random: the
    labelled members' labels shuffled across the clusters ``permutations`` times."""
    sizes = [sum(1 for m in members if m) for members in clusters]
    labels = [m for members in clusters for m in members if m]
    if not labels:
        return None
    rng = np.random.default_rng(seed)
    bounds = np.cumsum([0, *sizes])
    values = []
    for _ in range(permutations):
        dealt = [labels[i] for i in rng.permutation(len(labels))]
        shuffled = purity([dealt[a:b] for a, b in zip(bounds[:-1], bounds[1:])])
        values.append(shuffled.purity if shuffled else 0.0)
    return float(np.mean(values))


def cause_counts(labels: Sequence[str | None]) -> dict[str, int] | None:
    """How many of each label (sorted by name); None when nothing is labelled."""
    counts = Counter(label for label in labels if label)
    return dict(sorted(counts.items())) or None
