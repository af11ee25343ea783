"""Where the run stands, as the teacher's page says it: waiting for a run, live, or ended.

The station sees a run through the relay's teacher desk, which publishes the latched
teaching request for as long as the run's graph lives. When the desk has been gone for
``GONE_AFTER_S`` (a restarted relay is back within a few seconds), the run has ended, and
its last round report says how: stopped early (with the loop's reason), its budget spent,
or neither, which a station can only see as a run that stopped before its end (Ctrl-C, a
kill, a crash, or a teacher who was away past the idle limit); the coordinator's terminal
and the run's summary say which.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

GONE_AFTER_S = 5.0


@dataclass
class DeskWatch:
    """Whether the desk was ever seen, and since when it has been missing."""

    seen: bool = False
    missing_since: float | None = None

    def observe(self, present: bool, now: float) -> None:
        if present:
            self.seen, self.missing_since = True, None
        elif self.seen and self.missing_since is None:
            self.missing_since = now

    def gone(self, now: float) -> bool:
        return self.missing_since is not None and now - self.missing_since >= GONE_AFTER_S


def run_state(watch: DeskWatch, now: float, status: dict[str, Any]) -> dict[str, str]:
    """``{"state": waiting | live | ended, "message": ...}`` for the page (``status``: the
    station's view of the last round report, empty before the first)."""
    if not watch.seen:
        return {"state": "waiting", "message": "waiting for a run to start (it finds this "
                "station on the same ROS domain and namespace)"}
    if not watch.gone(now):
        return {"state": "live", "message": ""}
    used, budget = status.get("used"), status.get("budget")
    unit = status.get("unit", "demonstrations")
    if status.get("stopped"):
        return {"state": "ended", "message": f"The run has finished: it stopped early, "
                f"{status['stopped']}."}
    if unit == "demonstrations" and used is not None and budget is not None and used >= budget:
        return {"state": "ended", "message": f"The run has finished: {used} of {budget} "
                "demonstrations used, the whole budget."}
    if unit == "demonstrations":
        spent = f"{used or 0} of {budget} demonstrations used" if budget is not None else \
            "before its first round closed"
        return {"state": "ended", "message": f"The run stopped before its end ({spent}): it "
                "was interrupted or crashed, or its teacher was away past the idle limit; its "
                "terminal and summary.json say which."}
    return {"state": "ended", "message": f"The run has ended after {used or 0} demonstrations "
            f"(a budget of {budget} {unit}); its terminal and summary.json say whether it "
            "spent the budget."}
