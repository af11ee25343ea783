"""Pictures for the page: a frame as a data URI."""
from __future__ import annotations

import base64
import io

import numpy as np


def png_uri(hwc: np.ndarray, scale: int = 1, jpeg: bool = False) -> str:
    """A picture as a data URI: PNG (exact pixels, GridWorld), or JPEG (a camera picture,
    encoded in a fraction of PNG's time)."""
    from PIL import Image as PILImage

    picture = PILImage.fromarray(np.ascontiguousarray(hwc, np.uint8))
    if scale > 1:
        picture = picture.resize((picture.width * scale, picture.height * scale),
                                 PILImage.Resampling.NEAREST)
    buffer = io.BytesIO()
    picture.save(buffer, format="JPEG" if jpeg else "PNG", **({"quality": 85} if jpeg else {}))
    kind = "jpeg" if jpeg else "png"
    return f"data:image/{kind};base64," + base64.b64encode(buffer.getvalue()).decode()
