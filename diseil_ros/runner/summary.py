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
