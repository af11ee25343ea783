import math

import numpy as np

import pytest

from diseil_ros.core.prioritize import (ClusterMemory, choose_target, largest_mode, select_target,
                                        target_reason)

from .helpers import mode, partition


def test_largest_mode_ties_broken_by_mean_peak_loss():
    modes = [mode(0, [0, 1, 2], [0], 0.5), mode(1, [3, 4, 5], [1], 0.9), mode(2, [6], [2], 2.0)]
    assert largest_mode(modes).index == 1


def test_size_constraint_defeats_an_outlier():
    # sizes 5, 4, 1: the singleton has by far the highest severity but |C| >= |C*| - 1 = 4
    modes = [mode(0, [0, 1, 2, 3, 4], [0], 1.0), mode(1, [5, 6, 7, 8], [5], 1.5),
             mode(2, [9], [-5], 9.0)]
    target = select_target(partition(modes), ClusterMemory(), round_index=1)
    assert target.index == 1


def test_without_memory_the_most_severe_candidate_wins():
    modes = [mode(0, [0, 1, 2, 3], [0], 1.0), mode(1, [4, 5, 6, 7], [3], 0.8)]
    assert select_target(partition(modes), ClusterMemory(), round_index=2).index == 0


def test_memory_suppresses_a_just_corrected_mode():
    modes = [mode(0, [0, 1, 2, 3], [0], 1.0), mode(1, [4, 5, 6, 7], [3], 0.8)]
    memory = ClusterMemory(weight=0.5, recency=0.8, bandwidth=1.0)
    memory.add(mode(9, [0], [0], 1.0), round_index=1)
    target = select_target(partition(modes), memory, round_index=2)
    # mode 0: 1.0 * (1 - 0.5 * 0.8^0 * exp(0)) = 0.5 < 0.8
    assert modes[0].adjusted_severity == pytest.approx(0.5)
    assert modes[1].adjusted_severity == pytest.approx(0.8 * (1 - 0.5 * math.exp(-9 / 2)))
    assert target.index == 1


def test_memory_formula_recency_and_bandwidth_by_hand():
    memory = ClusterMemory(weight=0.5, recency=0.8, bandwidth=1.0)
    memory.add(mode(0, [0], [1.0], 1.0), round_index=1)
    part = partition([mode(0, [0], [0.0], 2.0)])
    # round 4: age 4 - 1 - 1 = 2, distance^2 = 1 -> sim = 0.64 * exp(-0.5)
    sim = 0.64 * math.exp(-0.5)
    assert memory.similarity([0.0], part.mean, part.scale, 4) == pytest.approx(sim)
    assert memory.adjusted_severity(part.modes[0], part, 4) == pytest.approx(2.0 * (1 - 0.5 * sim))


def test_memory_takes_the_closest_most_recent_entry_not_a_sum():
    memory = ClusterMemory(weight=1.0, recency=1.0, bandwidth=1.0)
    for r in range(3):
        memory.add(mode(0, [0], [0.0], 1.0), round_index=r)
    part = partition([mode(0, [0], [0.0], 2.0)])
    assert memory.adjusted_severity(part.modes[0], part, 3) == pytest.approx(0.0)


def test_memory_off_is_plain_severity():
    memory = ClusterMemory(weight=0.0)
    memory.add(mode(0, [0], [0.0], 1.0), round_index=1)
    part = partition([mode(0, [0], [0.0], 2.0)])
    assert memory.adjusted_severity(part.modes[0], part, 2) == pytest.approx(2.0)


def test_memory_uses_the_current_rounds_standardization():
    memory = ClusterMemory(weight=0.5, recency=1.0, bandwidth=1.0)
    memory.add(mode(0, [0], [2.0], 1.0), round_index=1)
    part = partition([mode(0, [0], [0.0], 1.0)])
    part.scale[:] = 2.0  # a raw distance of 2 is one standardized unit today
    assert memory.similarity([0.0], part.mean, part.scale, 2) == pytest.approx(math.exp(-0.5))


@pytest.mark.parametrize("kwargs", [dict(weight=1.5), dict(weight=-0.1), dict(recency=0.0),
                                    dict(recency=1.2), dict(bandwidth=0.0)])
def test_memory_parameters_are_range_checked(kwargs):
    with pytest.raises(ValueError):
        ClusterMemory(**kwargs)


def _draw_shares(rule, modes, draws=6000):
    part = partition(modes)
    memory = ClusterMemory(weight=0.0)
    rng = np.random.default_rng(7)
    counts = np.zeros(len(modes))
    for _ in range(draws):
        counts[choose_target(part, memory, 1, rule, rng).index] += 1
    return counts / draws


def test_the_severity_rule_is_eq_target():
    """Sizes 2 and 3: both are candidates (|C| >= 3 - 1), and the severer smaller one wins."""
    modes = [mode(0, [0, 1], [0.0], 1.0), mode(1, [2, 3, 4], [1.0], 0.5)]
    memory = ClusterMemory(weight=0.0)
    assert choose_target(partition(modes), memory, 1).index == \
        select_target(partition(modes), memory, 1).index == 0


@pytest.mark.parametrize("rule, want", [
    ("size_sampled", [2 / 3, 1 / 3]),  # sizes 2 and 1
    ("size_severity_sampled", [1 / 3, 2 / 3]),  # 2 x 1.0 against 1 x 4.0
    ("uniform_mode", [1 / 2, 1 / 2]),
])
def test_drawn_rules_pick_each_mode_with_its_probability(rule, want):
    modes = [mode(0, [0, 1], [0.0], 1.0), mode(1, [2], [5.0], 4.0)]
    assert _draw_shares(rule, modes) == pytest.approx(want, abs=0.02)


def test_a_drawn_rule_with_every_severity_zero_falls_back_to_size():
    modes = [mode(0, [0, 1, 2], [0.0], 0.0), mode(1, [3], [5.0], 0.0)]
    assert _draw_shares("size_severity_sampled", modes, 4000) == pytest.approx([0.75, 0.25],
                                                                              abs=0.03)


def test_rules_are_named_and_a_draw_needs_a_generator():
    modes = [mode(0, [0], [0.0], 1.0), mode(1, [1], [1.0], 1.0)]
    with pytest.raises(ValueError, match="unknown target rule"):
        choose_target(partition(modes), ClusterMemory(), 1, "biggest")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="needs a generator"):
        choose_target(partition(modes), ClusterMemory(), 1, "size_sampled")


def test_the_target_reason_names_the_rule_terms_and_the_rivals():
    # sizes 5, 4, 1; no memory: candidates are the modes of >= 4 failures, mode 1 is more severe
    modes = [mode(0, [0, 1, 2, 3, 4], [0], 1.0), mode(1, [5, 6, 7, 8], [5], 1.5),
             mode(2, [9], [-5], 9.0)]
    part = partition(modes)
    target = choose_target(part, ClusterMemory(), 1)
    assert target_reason(part, target, "severity") == (
        "mode 1: 4 of 10 failures, severity 1.50, memory-adjusted 1.50: the highest "
        "memory-adjusted severity of the 2 mode(s) with at least 4 failures; against "
        "mode 0 1.00 (5); 1 smaller mode(s) not candidates")


def test_a_drawn_targets_reason_gives_each_modes_probability():
    modes = [mode(0, [0, 1, 2], [0], 1.0), mode(1, [3], [5], 1.0)]
    part = partition(modes)
    choose_target(part, ClusterMemory(), 1, "size_sampled", np.random.default_rng(0))
    # P = 3/4 and 1/4
    assert target_reason(part, modes[1], "size_sampled") == (
        "mode 1: 1 of 4 failures, severity 1.00, memory-adjusted 1.00: drawn with probability "
        "0.25 (P proportional to its size); against mode 0 0.75")


def test_the_target_reason_of_a_single_mode_says_so():
    modes = [mode(0, [0, 1], [0], 2.0)]
    part = partition(modes)
    choose_target(part, ClusterMemory(), 1)
    assert target_reason(part, modes[0], "severity").endswith("; the only mode")
