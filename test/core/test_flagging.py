import numpy as np
import pytest

from diseil_ros.core.flagging import calibrate_threshold, flag_step

TRACE = [0.1, 0.5, 0.2, 0.6, 0.7, 0.1]


def test_first_sustained_crossing():
    # above eta=0.4: F T F T T F -> the first run of K=2 starts at t=3
    result = flag_step(TRACE, eta=0.4, run_length=2)
    assert (result.t_star, result.crossed) == (3, True)
    assert result.peak_loss == pytest.approx(0.7)


def test_k_one_is_the_first_crossing():
    assert flag_step(TRACE, eta=0.4, run_length=1).t_star == 1


def test_no_crossing_falls_back_to_argmax():
    result = flag_step(TRACE, eta=0.4, run_length=3)
    assert (result.t_star, result.crossed) == (4, False)


def test_equal_to_eta_is_not_above():
    result = flag_step([0.4, 0.4, 0.3], eta=0.4, run_length=1)
    assert (result.t_star, result.crossed) == (0, False)  # argmax ties go to the earliest


def test_trace_shorter_than_k_falls_back():
    result = flag_step([0.9, 0.8], eta=0.1, run_length=3)
    assert (result.t_star, result.crossed) == (0, False)


def test_run_must_fit_at_the_end():
    # a crossing only in the last step cannot satisfy K=2
    assert flag_step([0.0, 0.0, 0.9], eta=0.5, run_length=2).crossed is False


@pytest.mark.parametrize("bad", [[], [[0.1, 0.2]], [0.1, float("nan")]])
def test_bad_traces_are_rejected(bad):
    with pytest.raises(ValueError):
        flag_step(bad, eta=0.1, run_length=1)


def test_bad_run_length():
    with pytest.raises(ValueError, match="run_length"):
        flag_step(TRACE, eta=0.1, run_length=0)


def test_threshold_is_a_quantile_of_training_losses():
    losses = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert calibrate_threshold(losses, 0.5) == pytest.approx(2.0)
    assert calibrate_threshold(losses, 0.75) == pytest.approx(3.0)


@pytest.mark.parametrize("q", [0.0, 1.0, -0.1, 1.5])
def test_threshold_quantile_range(q):
    with pytest.raises(ValueError, match="quantile"):
        calibrate_threshold([1.0, 2.0], q)


def test_threshold_needs_losses():
    with pytest.raises(ValueError, match="empty"):
        calibrate_threshold([], 0.9)


def test_streaming_rule_fires_where_the_run_completes():
    """Diff-DAgger's gate reads eq:flag step by step: one isolated spike does not fire,
    two in a row fire at the second, and the offline t* is that step minus K - 1."""
    from diseil_ros.core.flagging import StreamingFlag

    losses = [0.1, 0.9, 0.1, 0.8, 0.9, 0.2]
    rule = StreamingFlag(0.5, 2)
    assert [rule.update(v) for v in losses] == [False, False, False, False, True, False]
    assert flag_step(losses, 0.5, 2).t_star == 3
    rule = StreamingFlag(0.5, 2)
    assert not any(rule.update(v) for v in [0.1, 0.9, 0.1, 0.9])
    with pytest.raises(ValueError):
        StreamingFlag(0.5, 0)
