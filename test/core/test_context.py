import numpy as np
import pytest

from diseil_ros.core.context import context_set

from .helpers import mode

Z = np.array([[0.0], [1.0], [2.0], [3.0], [10.0]])
PEAKS = np.array([0.1, 0.9, 0.2, 0.3, 0.4])


def test_representative_then_worst_then_farthest_point():
    target = mode(0, [0, 1, 2, 3, 4], [3.2], 0.4, rep=3)
    # S0 = {rep=3, worst=1}; farthest from {3, 1}: index 4 (min distance 7)
    assert context_set(target, Z, PEAKS, kappa=3) == [3, 1, 4]
    assert context_set(target, Z, PEAKS, kappa=2) == [3, 1]
    # kappa=5: after 4, indices 0 and 2 tie at min distance 1 -> lower index first
    assert context_set(target, Z, PEAKS, kappa=5) == [3, 1, 4, 0, 2]


def test_representative_that_is_also_the_worst():
    target = mode(0, [0, 1, 2, 3, 4], [3.2], 0.4, rep=1)
    # S0 = {1}; farthest from 1 is 4 (distance 9), then 3 (min distance 2 to {1, 4})
    assert context_set(target, Z, PEAKS, kappa=3) == [1, 4, 3]


def test_small_mode_caps_the_set():
    target = mode(0, [2], [2.0], 0.2, rep=2)
    assert context_set(target, Z, PEAKS, kappa=3) == [2]


def test_kappa_must_be_positive():
    with pytest.raises(ValueError, match="kappa"):
        context_set(mode(0, [0], [0], 0.1), Z, PEAKS, kappa=0)


def test_a9_and_a12_variants():
    target = mode(0, [0, 1, 2, 3, 4], [3.2], 0.4, rep=3)
    # no representative: worst (1), then farthest from {1}: 4
    assert context_set(target, Z, PEAKS, 3, "no_representative") == [1, 4, 3]
    # no worst-loss seed: rep (3), then farthest from {3}: 4 (7), then 0 (3)
    assert context_set(target, Z, PEAKS, 3, "no_worst") == [3, 4, 0]
    # no diversity fill: rep, worst, then by peak loss: 4 (0.4)
    assert context_set(target, Z, PEAKS, 3, "no_diversity") == [3, 1, 4]
    assert context_set(target, Z, PEAKS, 3, "top_peak") == [1, 4, 3]
    drawn = context_set(target, Z, PEAKS, 3, "random", np.random.default_rng(0))
    assert len(set(drawn)) == 3 and set(drawn) <= {0, 1, 2, 3, 4}
    assert drawn == context_set(target, Z, PEAKS, 3, "random", np.random.default_rng(0))
    with pytest.raises(ValueError, match="generator"):
        context_set(target, Z, PEAKS, 3, "random")
    with pytest.raises(ValueError, match="unknown context rule"):
        context_set(target, Z, PEAKS, 3, "nearest")  # type: ignore[arg-type]
