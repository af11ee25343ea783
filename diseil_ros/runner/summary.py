"""summary.json on disk."""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the coordinator imports this before it forks its nodes: nothing heavy
    from diseil_ros.core.records import RunSummary


def write_summary(summary: RunSummary, out_dir: str | Path) -> Path:
    return write_summary_file(summary, Path(out_dir) / "summary.json")


def write_summary_file(summary: RunSummary, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary.model_dump(mode="json"), indent=2) + "\n")
    return path


def outcome_lines(summary: RunSummary) -> list[str]:
    """What a finished run prints: the success it reached and, for a run that stopped before
    its budget was spent, why (the reason is otherwise only in summary.json)."""
    lines = [f"initial SR {summary.initial_success_rate:.3f} -> final SR "
             f"{summary.final_success_rate:.3f} after {summary.demonstrations_used} "
             f"demonstrations in {summary.wall_seconds:.1f} s"]
    if summary.stopped_early:
        lines.append(f"stopped early, in {summary.stopped_early}")
    return lines


def print_outcome(summary: RunSummary, out: Path) -> None:
    """A finished run's last words on stdout: its outcome, then its folder."""
    print("\n".join(outcome_lines(summary)))
    print(out)
