"""The progress bar's postfix names the step the loop is on and how long the last step of
the same kind took (an ETA for a step the bar cannot count)."""
from diseil_ros.runner import progress
from diseil_ros.runner.progress import PhaseClock


class Bar:
    def __init__(self):
        self.shown = []

    def set_postfix_str(self, text):
        self.shown.append(text)


def test_each_step_shows_how_long_its_kind_took_last_time(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    bar = Bar()
    clock = PhaseClock(bar)
    for text, kind, seconds in [("fit on D0", "fit", 40.0), ("held-out", "heldout", 12.0),
                                ("round 1: refit", "fit", 150.0), ("round 1 done", None, 0.5),
                                ("round 2: refit", "fit", 1.0)]:
        clock(text, kind)
        now[0] += seconds
    clock("round 2: held-out", "heldout")
    assert bar.shown == ["fit on D0", "held-out", "round 1: refit (~40 s, as the last one)",
                         "round 1 done", "round 2: refit (~2.5 min, as the last one)",
                         "round 2: held-out (~12 s, as the last one)"]


def test_without_a_bar_nothing_is_shown():
    PhaseClock(None)("fit", "fit")  # --no-progress: the loop calls it all the same
