"""What every figure shares: matplotlib on the headless Agg backend, one colour-blind-safe
palette (Okabe and Ito) with DISEIL the same colour everywhere, and figures written as PNG
files or as data URIs for the self-contained HTML reports."""
from __future__ import annotations

import base64
import io
from pathlib import Path
from typing import Any

# Okabe-Ito: distinguishable under the common colour-vision deficiencies
BLACK, ORANGE, SKY, GREEN, YELLOW, BLUE, VERMILLION, PURPLE = (
    "#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7")
GREY = "#999999"
DISEIL_COLOUR = BLUE  # DISEIL, in every figure
STRONGEST_BASELINE_COLOUR = ORANGE
STRONGEST_CONTROL_COLOUR = GREEN
OTHER_COLOURS = [VERMILLION, PURPLE, SKY, BLACK, YELLOW]
# modes in a round: the target is always vermillion; in the descriptor scatter the others
# take these in turn (the mode chart draws them all sky blue)
MODE_COLOURS = [SKY, GREEN, PURPLE, YELLOW, BLACK, GREY, BLUE]
TARGET_COLOUR = VERMILLION


def pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "axes.spines.top": False,
                         "axes.spines.right": False})
    return plt


def save_png(fig: Any, path: Path, dpi: int = 130) -> Path:
    plt = pyplot()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def data_uri(fig: Any, dpi: int = 110) -> str:
    """The figure as a PNG data URI (the figure is closed)."""
    plt = pyplot()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()


def png_data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode()
