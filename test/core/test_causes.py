"""Failure causes against the partition: A13's purity, its chance level, the round's fields."""
from dataclasses import replace

import numpy as np
import pytest

from diseil_ros.core.causes import cause_counts, chance_purity, purity
from diseil_ros.core.prescribe import Kind, Prescription
from diseil_ros.core.records import cause_fields
from diseil_ros.core.types import Allocation, Start

from .helpers import failure, mode, partition


def test_purity_is_the_mean_dominant_share_and_ignores_unlabelled_members():
    found = purity([["a", "a", "b"], ["c", None], [None]])
    assert found.purity == pytest.approx((2 / 3 + 1) / 2)
    assert found.causes == pytest.approx(1.5) and found.clusters == 2
    assert purity([[None]]) is None


def test_chance_purity_of_two_pairs_of_two_labels_is_two_thirds():
    """{a, a, b, b} dealt into two pairs: 2 of the 6 deals make both pure (purity 1), the
    other 4 mix both (1/2): 2/6 + 4/6 * 1/2 = 2/3."""
    value = chance_purity([["a", "b"], ["a", "b"]], permutations=20_000, seed=1)
    assert value == pytest.approx(2 / 3, abs=0.01)
    assert chance_purity([["a", "b"], ["a", "b"]]) == chance_purity([["b", "a"], ["b", "a"]])


def test_singletons_are_pure_by_chance():
    assert chance_purity([["a"], ["b"], ["c"]]) == 1.0


def test_counts_are_sorted_and_skip_unlabelled():
    assert cause_counts(["b", None, "a", "b", ""]) == {"a": 1, "b": 2}
    assert cause_counts([None]) is None


def test_a_round_records_the_causes_of_its_failures_its_citation_and_its_modes():
    causes = ["stuck", "stuck", "loop", "loop", "loop"]
    failures = [replace(failure(10 + i, [float(i)]), true_cause=c) for i, c in enumerate(causes)]
    modes = [mode(0, [0, 1, 2], [0.0], 1.0), mode(1, [3, 4], [1.0], 1.0)]
    part = partition(modes)
    allocation = Allocation(part, target=modes[0], largest=modes[0], context=[0])
    start = Start(config=np.zeros(10))
    prescription = Prescription(kind=Kind.SELECT, cited=(12,), start=start, prescriber="rep")
    fields = cause_fields(failures, prescription, allocation)
    assert fields["failure_causes"] == {"loop": 3, "stuck": 2}
    assert fields["cited_causes"] == ["loop"]
    assert fields["target_mode_causes"] == {"loop": 1, "stuck": 2}
    assert fields["cause_purity"] == pytest.approx((2 / 3 + 1) / 2)
    assert 0.5 < fields["cause_purity_chance"] < fields["cause_purity"]
    assert cause_fields([failure(1, [0.0])], prescription, allocation) == {}
