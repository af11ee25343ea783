"""The run's progress bar: demonstrations spent against the budget (tqdm's own rate and
ETA), and, beside it, the step the loop is on with how long the same kind of step took the
last time, an ETA for steps the bar cannot count (a fit in the policy node's process, a
screening pool, the expert's demonstration)."""
from __future__ import annotations

import sys
import threading
import time
from typing import Any

from diseil_ros.config import RunConfig


def progress_bar(cfg: RunConfig, enabled: bool, done: int = 0) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    bar = tqdm(total=cfg.budget, initial=done, desc=f"{cfg.task}/{cfg.obs}/{cfg.method} seed {cfg.seed}",
               unit="demo", file=sys.stderr, leave=False)
    threading.Thread(target=_keep_fresh, args=(bar,), name="progress", daemon=True).start()
    return bar


def _keep_fresh(bar: Any, every_s: float = 1.0) -> None:
    """Redraw ``bar`` every second until it is closed: tqdm redraws only on an update, and
    a step (a held-out evaluation of a robot task) can take minutes, with the elapsed time
    standing still meanwhile."""
    while not bar.disable:
        time.sleep(every_s)
        try:
            if not bar.disable:
                bar.refresh()
        except Exception:  # closed under the redraw
            return


class PhaseClock:
    """``clock(text, kind)`` shows ``text`` as the bar's postfix, with the seconds the last
    step of the same ``kind`` took; a step ends when the next one is shown."""

    def __init__(self, bar: Any) -> None:
        self.bar = bar
        self.last: dict[str, float] = {}  # kind -> seconds its latest step took
        self.kind: str | None = None
        self.started = time.monotonic()

    def __call__(self, text: str, kind: str | None = None) -> None:
        now = time.monotonic()
        if self.kind is not None:
            self.last[self.kind] = now - self.started
        self.kind, self.started = kind, now
        if self.bar is None:
            return
        if kind in self.last:
            text += f" (~{_duration(self.last[kind])}, as the last one)"
        self.bar.set_postfix_str(text)


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min"
