import numpy as np
import pytest

from diseil_ros.acquisition.diffdagger_rule import first_query, loss_threshold


def test_threshold_is_the_alpha_quantile_of_the_dataset():
    assert loss_threshold(np.arange(101.0)) == pytest.approx(99.0)
    with pytest.raises(ValueError):
        loss_threshold(np.array([]))


def test_two_consecutive_crossings_query_the_expert():
    # one isolated spike does not fire; two in a row fire at the second
    assert first_query([0.1, 0.9, 0.1, 0.8, 0.9, 0.2], threshold=0.5) == 4
    assert first_query([0.1, 0.9, 0.1, 0.9], threshold=0.5) is None
    # a wider window lets separated crossings count: steps 1 and 3 are within 3 steps
    assert first_query([0.1, 0.9, 0.1, 0.9], threshold=0.5, patience=2, window=3) == 3
    with pytest.raises(ValueError):
        first_query([0.1], 0.5, patience=3, window=2)
