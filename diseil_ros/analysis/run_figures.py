"""The figures of one run's report (``analysis.run_report``), each as a data URI."""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from diseil_ros.analysis.figures import (BLUE, DISEIL_COLOUR, GREEN, GREY, MODE_COLOURS, ORANGE,
                                         PURPLE, SKY, TARGET_COLOUR, VERMILLION, data_uri, pyplot)
from diseil_ros.analysis.stats import pca_2d
from diseil_ros.core.records import RoundRecord


def success_curve(curve: Sequence[float], n_episodes: int, method: str) -> str:
    """Held-out success after 0..n demonstrations, with a binomial +-1 s.e. band."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.4))
    p = np.asarray(curve, float)
    se = np.sqrt(p * (1 - p) / max(1, n_episodes))
    x = np.arange(len(p))
    colour = DISEIL_COLOUR if method == "diseil" else ORANGE
    ax.plot(x, 100 * p, "-o", color=colour, markersize=3, label=method)
    ax.fill_between(x, 100 * (p - se), 100 * (p + se), color=colour, alpha=0.2,
                    label="±1 binomial s.e.")
    ax.set_xlabel("demonstrations collected")
    ax.set_ylabel("held-out success (%)")
    ax.set_title(f"held-out success, n = {n_episodes} episodes per point")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    return data_uri(fig)


def mode_chart(rounds: Sequence[RoundRecord]) -> str:
    """Each round's failure modes as a stacked bar, largest first: the target hatched in
    vermillion, every other mode sky blue, the segments parted by white edges (two colours,
    both in the legend)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.4))
    for r in rounds:
        sizes = r.mode_sizes or []
        order = sorted(range(len(sizes)), key=lambda i: -sizes[i])
        bottom = 0
        for i in order:
            is_target = i == r.target_mode_index
            ax.bar(r.round, sizes[i], bottom=bottom, width=0.75,
                   color=TARGET_COLOUR if is_target else SKY,
                   edgecolor="white", linewidth=1.2, hatch="//" if is_target else None)
            bottom += sizes[i]
        if not sizes:
            ax.text(r.round, 0.2, "–", ha="center", color=GREY)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=TARGET_COLOUR, hatch="//", label="target mode"),
                       Patch(color=SKY, label="other modes (largest first)")], fontsize=8,
              loc="upper right")
    ax.set_xlabel("round")
    ax.set_ylabel("failures")
    ax.set_title("failure modes per round (one bar segment per mode)")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.yaxis.get_major_locator().set_params(integer=True)  # failures are counted
    ax.grid(alpha=0.3, axis="y")
    return data_uri(fig)


def descriptor_scatter(mode_set: Any, round_index: int) -> str:
    """The round's failures in the standardized descriptor space, projected on its first
    two principal axes: colour is the mode, a star each mode's representative, a black
    ring the context set S, and the target mode's points are drawn larger."""
    plt = pyplot()
    std = np.asarray(mode_set.standardized, float).reshape(-1, mode_set.descriptor_dim)
    xy = pca_2d(std)
    fig, ax = plt.subplots(figsize=(3.4, 3.1))
    others = 0
    for m in mode_set.modes:
        members = list(m.member_indices)
        target = m.mode_index == mode_set.target_mode_index
        colour = TARGET_COLOUR if target else MODE_COLOURS[others % len(MODE_COLOURS)]
        others += 0 if target else 1
        ax.scatter(xy[members, 0], xy[members, 1], s=55 if target else 22, color=colour,
                   edgecolor="black" if target else "none", linewidth=0.5,
                   label=f"mode {m.mode_index} ({len(members)})" + (" target" if target else ""))
        rep = m.representative_index
        ax.scatter(xy[rep, 0], xy[rep, 1], marker="*", s=160, color=colour, edgecolor="black",
                   linewidth=0.7, zorder=4)
    context = list(mode_set.context_indices)
    ax.scatter([], [], marker="*", s=120, color="white", edgecolor="black", linewidth=0.7,
               label="a mode's representative")
    if context:
        ax.scatter(xy[context, 0], xy[context, 1], s=170, facecolor="none", edgecolor="black",
                   linewidth=1.2, zorder=5, label="context set S")
    ax.set_title(f"round {round_index}: {mode_set.n_failures} failures, k = {mode_set.k}",
                 fontsize=9)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    ax.grid(alpha=0.3)
    return data_uri(fig, dpi=100)


def per_round(rounds: Sequence[RoundRecord], series: dict[str, Sequence[float | None]],
              title: str, ylabel: str) -> str:
    """Line plots of per-round values (None: not measured that round)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    x = [r.round for r in rounds]
    for (label, values), colour in zip(series.items(), [BLUE, ORANGE, GREEN, PURPLE]):
        y = [math.nan if v is None else float(v) for v in values]
        ax.plot(x, y, "-o", markersize=3, color=colour, label=label)
    ax.set_xlabel("round")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.grid(alpha=0.3)
    if len(series) > 1:
        ax.legend(fontsize=8)
    return data_uri(fig)


TIMING_PARTS = [("fit", "fit_seconds", BLUE), ("held-out evaluation", None, SKY),
                ("screening rollouts", "rollout_seconds", ORANGE),
                ("method (flag, cluster, prescribe)", "method_seconds", VERMILLION),
                ("expert / teacher", "expert_seconds", GREEN)]


def stacked_timings(rounds: Sequence[RoundRecord]) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.4))
    x = [r.round for r in rounds]
    bottom = np.zeros(len(rounds))
    for label, name, colour in TIMING_PARTS:
        if name is None:  # held-out evaluation: the shared part that is not the fit
            values = np.array([max(0.0, r.timings.shared_seconds - r.timings.fit_seconds)
                               for r in rounds])
        else:
            values = np.array([getattr(r.timings, name) for r in rounds])
        ax.bar(x, values, bottom=bottom, color=colour, label=label, width=0.75)
        bottom += values
    ax.set_xlabel("round")
    ax.set_ylabel("seconds")
    ax.set_title("where each round's wall time went")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(alpha=0.3, axis="y")
    return data_uri(fig)
