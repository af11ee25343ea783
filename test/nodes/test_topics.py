"""Rollout id ranges: a restarted node never numbers a rollout its earlier life ran."""
import pytest

from diseil_ros.nodes import topics


def test_a_restarted_node_numbers_its_rollouts_past_its_earlier_incarnations(monkeypatch):
    monkeypatch.delenv(topics.INCARNATION_ENV, raising=False)
    first = [next(topics.node_rollout_ids(topics.EXPERT_ROLLOUTS)) for _ in range(2)]
    assert first == [topics.EXPERT_ROLLOUTS] * 2  # the same life, started twice: the same ids
    monkeypatch.setenv(topics.INCARNATION_ENV, "3")  # the third restart, the limit
    ids = topics.node_rollout_ids(topics.EXPERT_ROLLOUTS)
    third = [next(ids) for _ in range(3)]
    assert third[0] == topics.EXPERT_ROLLOUTS + 3 * topics.INCARNATION_STRIDE
    assert third == sorted(set(third))
    assert third[-1] < topics.PRESCRIBER_ROLLOUTS  # still inside the relay's range


@pytest.mark.parametrize("incarnation", ["8", "-1"])
def test_an_incarnation_past_the_ranges_is_refused(monkeypatch, incarnation):
    monkeypatch.setenv(topics.INCARNATION_ENV, incarnation)
    with pytest.raises(ValueError, match="must be in"):
        topics.node_rollout_ids(topics.PRESCRIBER_ROLLOUTS)
