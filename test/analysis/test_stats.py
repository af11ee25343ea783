"""The analysis statistics against hand-computed cases."""
import math

import numpy as np
import pytest

from diseil_ros.analysis.stats import pca_2d, pearson, purity, silhouette


def test_silhouette_of_two_pairs_on_a_line():
    """Points 0, 1 | 4, 5. Point 0: a = 1, b = (4 + 5) / 2 = 4.5, s = 3.5 / 4.5 = 7/9;
    point 1: a = 1, b = (3 + 4) / 2 = 3.5, s = 5/7; 4 and 5 mirror them. Mean 47/63."""
    points = np.array([[0.0], [1.0], [4.0], [5.0]])
    assert silhouette(points, [0, 0, 1, 1]) == pytest.approx(47 / 63)
    from sklearn.metrics import silhouette_score

    assert silhouette(points, [0, 0, 1, 1]) == pytest.approx(silhouette_score(points, [0, 0, 1, 1]))


def test_a_point_alone_in_its_cluster_scores_zero():
    """0, 1 | 10: s = 9/10 and 8/9 for the pair, 0 for the singleton; mean 161/270."""
    assert silhouette(np.array([[0.0], [1.0], [10.0]]), [0, 0, 1]) == pytest.approx(161 / 270)


def test_silhouette_needs_two_to_n_minus_one_clusters():
    with pytest.raises(ValueError, match="2 to n-1 clusters"):
        silhouette(np.zeros((3, 2)), [0, 0, 0])


def test_purity_and_causes_per_cluster():
    """{a, a, b}: 2/3 share, 2 causes; {c}: 1, 1; an unlabelled cluster is left out."""
    result = purity([["a", "a", "b"], ["c"], [None, None]])
    assert result is not None
    assert result.purity == pytest.approx(5 / 6) and result.causes == pytest.approx(1.5)
    assert result.clusters == 2
    assert purity([[None], []]) is None


def test_pearson_r_and_its_fisher_interval():
    """x = 1..4, y = 2, 4, 5, 9: r = 11 / sqrt(5 * 26); n = 4 so the z interval is
    atanh(r) ± 1.959964 (standard error 1)."""
    c = pearson([1, 2, 3, 4], [2, 4, 5, 9])
    assert c is not None and c.n == 4
    assert c.r == pytest.approx(11 / math.sqrt(130))
    z = math.atanh(11 / math.sqrt(130))
    assert c.low == pytest.approx(math.tanh(z - 1.959964), abs=1e-6)
    assert c.high == pytest.approx(math.tanh(z + 1.959964), abs=1e-6)
    assert pearson([1, 2, 3], [1, 2, 3]) is None  # too few pairs
    assert pearson([1, 1, 1, 1], [1, 2, 3, 4]) is None  # constant


def test_pca_projects_a_line_onto_its_first_axis():
    points = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0], [2.0, 4.0, 0.0]])
    xy = pca_2d(points)
    assert xy[:, 0] == pytest.approx([-math.sqrt(5), 0.0, math.sqrt(5)])
    assert xy[:, 1] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
