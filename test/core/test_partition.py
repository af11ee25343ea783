import numpy as np
import pytest

from diseil_ros.core.partition import k_max_for, majority_label, partition_failures, standardize

TWO_GROUPS = np.array([[0, 0], [0, 1], [1, 0], [10, 10], [10, 11], [11, 10]], float)


def test_standardize_by_hand():
    z, mean, scale = standardize(np.array([[0.0, 5.0], [2.0, 5.0]]))
    assert np.allclose(z, [[-1.0, 0.0], [1.0, 0.0]])  # constant column maps to 0
    assert np.allclose(mean, [1.0, 5.0]) and np.allclose(scale, [1.0, 1.0])


@pytest.mark.parametrize("n,expected", [(4, 3), (5, 4), (7, 6), (10, 6), (3, 2), (2, 2)])
def test_k_max(n, expected):
    assert k_max_for(n) == expected


def test_fewer_than_four_failures_are_singletons():
    part = partition_failures(TWO_GROUPS[:3], [0.1, 0.2, 0.3])
    assert not part.clustered and part.k == 3 and part.silhouette is None
    assert [m.members for m in part.modes] == [[0], [1], [2]]
    assert [m.representative for m in part.modes] == [0, 1, 2]
    assert [m.mean_peak_loss for m in part.modes] == pytest.approx([0.1, 0.2, 0.3])


def test_two_separated_groups_give_k_two():
    peaks = [1.0, 2.0, 3.0, 0.5, 0.5, 0.5]
    part = partition_failures(TWO_GROUPS, peaks)
    assert part.clustered and part.k == 2
    assert sorted(sorted(m.members) for m in part.modes) == [[0, 1, 2], [3, 4, 5]]
    first = part.mode_of(0)
    # mean (1/3, 1/3): (0,0) is nearer than (0,1) or (1,0)
    assert first.representative == 0
    assert first.mean_peak_loss == pytest.approx(2.0)
    assert np.allclose(first.centroid, [1 / 3, 1 / 3])
    assert part.mode_of(3).representative == 3
    assert set(part.silhouette_by_k) == {2, 3, 4, 5}
    assert part.silhouette == max(part.silhouette_by_k.values())


def test_three_groups_are_found():
    x = np.array([[0, 0], [0, 1], [20, 0], [20, 1], [0, 20], [1, 20]], float)
    assert partition_failures(x, np.ones(6)).k == 3


def test_fixed_k_overrides_the_sweep():
    part = partition_failures(TWO_GROUPS, np.ones(6), fixed_k=3)
    assert part.k == 3 and list(part.silhouette_by_k) == [3]


def test_majority_root_cause_names_the_mode():
    labels = ["timeout", "wrong_turn", "wrong_turn", "oscillation", "oscillation", None]
    part = partition_failures(TWO_GROUPS, np.ones(6), labels)
    assert part.mode_of(0).label == "wrong_turn"
    assert part.mode_of(3).label == "oscillation"


def test_majority_label_ties_and_blanks():
    assert majority_label(["b", "a", "b", None]) == "b"
    assert majority_label(["b", "a"]) == "a"
    assert majority_label([None, ""]) is None


def test_mismatched_inputs_are_rejected():
    with pytest.raises(ValueError, match="peak losses"):
        partition_failures(TWO_GROUPS, [1.0, 2.0])
