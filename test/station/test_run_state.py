"""What the page says of the run: waiting, live, and each way it ends, from the desk's
presence and the last round report (hand-made cases)."""
from diseil_ros.station.run_state import GONE_AFTER_S, DeskWatch, run_state

SPENT = {"round": 3, "used": 3, "budget": 3, "unit": "demonstrations", "stopped": ""}


def _gone(status, seconds=GONE_AFTER_S):
    watch = DeskWatch()
    watch.observe(True, 0.0)
    watch.observe(False, 10.0)
    return run_state(watch, 10.0 + seconds, status)


def test_before_any_desk_the_station_waits_for_a_run():
    assert run_state(DeskWatch(), 0.0, {})["state"] == "waiting"


def test_a_desk_missing_for_less_than_the_grace_is_still_live():
    """A restarted relay is back within a few seconds."""
    assert _gone(SPENT, GONE_AFTER_S - 0.5) == {"state": "live", "message": ""}
    watch = DeskWatch()
    watch.observe(True, 0.0)
    watch.observe(False, 1.0)
    watch.observe(True, 2.0)  # back
    assert run_state(watch, 100.0, SPENT)["state"] == "live"


def test_a_spent_budget_is_a_finished_run():
    end = _gone(SPENT)
    assert end["state"] == "ended" and "3 of 3 demonstrations used, the whole budget" in end["message"]


def test_an_early_stop_says_the_loops_reason():
    end = _gone({**SPENT, "used": 1, "stopped": "no failure in 5 pools of 60 episodes"})
    assert end["message"] == ("The run has finished: it stopped early, no failure in 5 pools of "
                              "60 episodes.")


def test_a_desk_gone_with_budget_left_is_a_run_that_stopped_before_its_end():
    end = _gone({**SPENT, "used": 1})
    assert end["state"] == "ended" and "stopped before its end (1 of 3 demonstrations used)" \
        in end["message"]
    assert "before its first round closed" in _gone({})["message"]


def test_another_budget_unit_is_not_called_spent():
    end = _gone({**SPENT, "used": 4, "budget": 40, "unit": "expert steps"})
    assert "after 4 demonstrations (a budget of 40 expert steps)" in end["message"]
    assert "finished" not in end["message"]
