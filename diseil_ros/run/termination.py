"""SIGTERM ends a run the way Ctrl-C does.

``timeout``, docker and systemd stop a program with SIGTERM, whose default action kills the
process outright: no end record, no partial summary, nodes left running. The run's entry
points turn it into ``Terminated``, a KeyboardInterrupt, so that everything that handles
Ctrl-C (stopping the nodes, recording ``ended: interrupted``, the partial summary) handles
it too; the process then exits 143 (128 + 15) instead of 130. No rclpy here: the
coordinator installs this before it forks its nodes.
"""
from __future__ import annotations

import signal
import sys
from types import FrameType


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where SIGINT raises KeyboardInterrupt."""


def interrupt_on_sigterm() -> None:
    def _raise(signum: int, frame: FrameType | None) -> None:
        raise Terminated()
    signal.signal(signal.SIGTERM, _raise)


def signal_name(err: KeyboardInterrupt) -> str:
    return "SIGTERM" if isinstance(err, Terminated) else "SIGINT"


def exit_status(err: KeyboardInterrupt) -> int:
    """What a shell reports for a program the signal ended: 128 + its number."""
    return 128 + (signal.SIGTERM if isinstance(err, Terminated) else signal.SIGINT)


def report_interrupted(program: str, err: KeyboardInterrupt, stopped: str) -> int:
    """Say on stderr which signal ended the run and what was stopped; the exit status."""
    print(f"{program}: interrupted ({signal_name(err)}); {stopped}", file=sys.stderr)
    return exit_status(err)
