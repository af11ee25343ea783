"""The bench report's analyses on hand-made summaries, and the paper's numbers file."""
import pytest

from diseil_ros.analysis.bench_analyses import (bridged_share, confidence_correlations,
                                                cost_rows, k_distribution, mean_silhouette)
from diseil_ros.analysis.bench_report import paper_numbers


def _round(k, clustered, kind="SELECT", sr=0.5, confidence=None, goodness=1.0, shared=2.0,
           rollout=1.0, method=0.5, expert=0.5, n_failures=5, silhouette=0.5, tokens=0):
    return {"k": k, "clustered": clustered, "prescription_kind": kind, "success_rate": sr,
            "confidence": confidence, "goodness": goodness, "n_failures": n_failures,
            "silhouette": silhouette if clustered else None,
            "reasoning": {"prompt_tokens": tokens, "completion_tokens": 0} if tokens else None,
            "timings": {"shared_seconds": shared, "rollout_seconds": rollout,
                        "method_seconds": method, "expert_seconds": expert}}


def test_k_distribution_and_the_rounds_that_never_cluster():
    runs = [{"rounds": [_round(3, True), _round(3, True), _round(2, True), _round(3, False)]}]
    dist = k_distribution(runs)
    assert dist["rounds"] == 4 and dist["unclustered"] == pytest.approx(25.0)
    assert dist["k_share"] == pytest.approx({3: 200 / 3, 2: 100 / 3})


def test_mean_silhouette_counts_clustered_rounds_only():
    runs = [{"rounds": [_round(3, True, silhouette=0.4), _round(2, True, silhouette=0.6),
                        _round(1, False)]}]
    assert mean_silhouette(runs) == pytest.approx({"mean": 0.5, "se": 0.1, "n": 2})


def test_bridged_share():
    runs = [{"rounds": [_round(2, True, "BRIDGE"), _round(2, True), _round(2, True),
                        _round(2, True, "BRIDGE")]}]
    assert bridged_share(runs) == {"rounds": 4, "share": 50.0}


def test_confidence_against_the_change_in_success():
    """ΔSR per round: +10, +20, +5, +30 points from 0.5; confidence 40, 60, 30, 90."""
    rounds = [_round(2, True, sr=sr, confidence=c, goodness=g) for sr, c, g in
              [(0.6, 40, 1.0), (0.8, 60, 2.0), (0.85, 30, 0.5), (1.15, 90, 3.0)]]
    corr = confidence_correlations([{"initial_success_rate": 0.5, "rounds": rounds}])
    from diseil_ros.analysis.stats import pearson

    assert corr["ΔSR"].r == pytest.approx(pearson([40, 60, 30, 90], [10, 20, 5, 30]).r)
    assert corr["goodness"].r == pytest.approx(pearson([40, 60, 30, 90], [1, 2, 0.5, 3]).r)
    assert confidence_correlations([{"initial_success_rate": 0.5, "rounds": [_round(2, True)]}]) is None


def test_cost_rows_first_round_and_all_rounds():
    """DISEIL rounds of 4 s (shared 2, screening 1, method 0.5, expert 0.5) and 6 s;
    SafeDAgger's of 3 s with a 0.5 s watched rollout: the add-on is DISEIL's own stages
    less that rollout, 1 + 0.5 - 0.5 = +1 in every round (the paper's definition, not the
    rounds' difference, +1 and +2)."""
    diseil = [{"rounds": [_round(2, True, tokens=100), _round(2, True, shared=4.0, tokens=300)]}]
    safe = [{"rounds": [_round(0, False, shared=2.0, rollout=0.5, method=0.0, expert=0.5)]}]
    rows = dict(cost_rows(diseil, safe))
    assert rows["P1"] == ("3.00", "4.00", "2.00", "1.00", "+1.00", "100")
    assert rows["all rounds"] == ("3.00", "5.00", "3.00", "1.00", "+1.00", "200")
    assert cost_rows(diseil, []) == []


def test_the_paper_numbers_file_names_its_tables():
    paper = paper_numbers()
    assert paper["table1"]["rows"]["gridworld/image"]["methods"]["diseil"] == [91.3, 0.6]
    assert paper["ladder"]["rows"]["door/image"]["a3-greedy"] == 81.8
    for section in paper.values():
        assert "source" in section  # every number says where it was printed
