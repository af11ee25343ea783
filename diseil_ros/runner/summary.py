"""summary.json on disk."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def write_summary(summary: dict[str, Any], out_dir: str | Path) -> Path:
    return write_summary_file(summary, Path(out_dir) / "summary.json")


def write_summary_file(summary: dict[str, Any], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2, default=_jsonable) + "\n")
    return path


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def outcome_lines(summary: dict[str, Any]) -> list[str]:
    """What a finished run prints: the success it reached and, for a run that stopped before
    its budget was spent, why (the reason is otherwise only in summary.json)."""
    lines = [f"initial SR {summary['initial_success_rate']:.3f} -> final SR "
             f"{summary['final_success_rate']:.3f} after {summary['demonstrations_used']} "
             f"demonstrations in {summary['wall_seconds']:.1f} s"]
    if summary.get("stopped_early"):
        lines.append(f"stopped early, in {summary['stopped_early']}")
    return lines
