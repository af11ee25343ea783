"""The three frames of a cited failure (start, t*, end) as PNG bytes for the VLM."""
from __future__ import annotations

import io
from typing import Any

import numpy as np

from diseil_ros.core.types import Failure
from diseil_ros.reasoning.prompts import FRAME_NAMES
from diseil_ros.tasks.base import Task


def encode_png(rgb: np.ndarray) -> bytes:
    """(H, W, 3) uint8 -> an 8-bit RGB PNG (Pillow, zlib level 6)."""
    from PIL import Image

    arr = np.ascontiguousarray(rgb, dtype=np.uint8)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"a frame is (H, W, 3) uint8, got shape {arr.shape}")
    buffer = io.BytesIO()
    Image.fromarray(arr, "RGB").save(buffer, format="PNG", compress_level=6)
    return buffer.getvalue()


def key_states(task: Task[Any], failure: Failure) -> list[np.ndarray]:
    """Privileged states at the start, at t* and at the end of a failed episode."""
    start = task.anchor(task.reset(np.asarray(failure.start_config, float)[None, :]))[0]
    end = failure.final_state if failure.final_state is not None else failure.anchor_state
    return [start, np.asarray(failure.anchor_state, float), np.asarray(end, float)]


def failure_frames(task: Task[Any], failure: Failure) -> tuple[list[str], list[bytes]]:
    """(frame names as recorded, PNG bytes) for the perception call."""
    pictures = task.render_frames(np.stack(key_states(task, failure)))
    names = [f"ep{failure.episode_id}:{name}" for name in FRAME_NAMES]
    return names, [encode_png(p) for p in pictures]
