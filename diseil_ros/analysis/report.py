"""Tables and figures from aggregated results: the paper's Table 1 layout, the goodness
table, learning curves and the budget figure."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from diseil_ros.analysis.aggregate import ahead_of_all

PAPER_COLUMNS = ["safedagger", "dropoutdagger", "ensembledagger", "thriftydagger", "stagger",
                 "diffdagger", "diseil"]
LABELS = {"safedagger": "Safe", "dropoutdagger": "Dropout", "ensembledagger": "Ensemble",
          "thriftydagger": "Thrifty", "stagger": "Stagger", "diffdagger": "Diff-DAgger",
          "diseil": "DISEIL (ours)", "a2-random": "A2 random", "a3-greedy": "A3 greedy",
          "a8-fallback": "A8 fallback", "a1-no-memory": "A1 no memory", "a11-k2": "A11 k=2",
          "a11-k3": "A11 k=3", "a11-k4": "A11 k=4", "a11-k5": "A11 k=5",
          "a4-select-representative": "A4 representative", "a7-rule-no-bridge": "A7 no bridge"}


def _columns(results: dict[str, Any]) -> list[str]:
    present = {m for s in results.values() for m in s["methods"]}
    ordered = [m for m in PAPER_COLUMNS if m in present]
    return ordered + sorted(present - set(ordered))


def table_markdown(results: dict[str, Any]) -> str:
    """Final held-out SR (%), mean ± s.e.; a method in bold leads every other one of its
    row, paired by seed, by more than 2 s.e. (a row may have none). A dagger marks a method
    that stopped early for lack of failures in some seed."""
    columns = _columns(results)
    head = ["Task", "Obs", "B", "\\|D0\\|", "Init SR"] + [LABELS.get(m, m) for m in columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for setting in results.values():
        methods = setting["methods"]
        best = {m for m in methods if ahead_of_all(m, methods)}
        cells = [setting["task"], setting["obs"], str(setting["budget"]), str(setting["d0_size"]),
                 f"{setting['initial_sr']:.1f}"]
        for m in columns:
            if m not in methods:
                cells.append("--")
                continue
            v = methods[m]
            text = f"{v['mean']:.1f}±{v['se']:.1f}" + ("†" if v["stopped_early"] else "")
            cells.append(f"**{text}**" if m in best else text)
        lines.append("| " + " | ".join(cells) + " |")
    commits = sorted({c for setting in results.values() for c in setting.get("commits", [])})
    if commits and commits != ["not recorded"]:  # summaries before the commit was recorded
        lines += ["", (f"Every run at diseil_ros {commits[0]}." if len(commits) == 1 else
                       "**The runs are of several commits**, so this is not one table: "
                       + ", ".join(commits) + ".")]
    return "\n".join(lines) + "\n"


def paired_markdown(results: dict[str, Any]) -> str:
    """Each method minus DISEIL, paired by seed: mean ± s.e. in points of final held-out
    success, and the seeds it won out of those both ran; then its expert steps per run."""
    columns = [m for m in _columns(results) if m != "diseil"]
    lines = ["| Task | Obs | B | DISEIL | " + " | ".join(LABELS.get(m, m) for m in columns) + " |",
             "|" + "---|" * (4 + len(columns))]
    for setting in results.values():
        methods = setting["methods"]
        ref = methods.get("diseil")
        cells = [setting["task"], setting["obs"], str(setting["budget"]),
                 f"{ref['mean']:.1f}±{ref['se']:.1f}" if ref else "--"]
        for m in columns:
            d = methods.get(m, {}).get("paired_vs_diseil")
            cells.append(f"{d['mean']:+.1f}±{d['se']:.1f} ({d['won']}/{d['n']})" if d else "--")
        lines.append("| " + " | ".join(cells) + " |")
    effort = ["| Task | Obs | B | " + " | ".join(LABELS.get(m, m) for m in ["diseil", *columns]) + " |",
              "|" + "---|" * (4 + len(columns))]
    for setting in results.values():
        cells = [setting["task"], setting["obs"], str(setting["budget"])]
        for m in ["diseil", *columns]:
            e = setting["methods"].get(m, {}).get("expert_steps")
            cells.append(f"{e['mean']:.1f}±{e['se']:.1f}" if e else "--")
        effort.append("| " + " | ".join(cells) + " |")
    return ("Paired against DISEIL (points, mean ± s.e. over seeds; seeds won / seeds):\n\n"
            + "\n".join(lines) + "\n\nExpert steps per run (mean ± s.e.):\n\n"
            + "\n".join(effort) + "\n")


def goodness_markdown(results: dict[str, Any]) -> str:
    """Per-demonstration goodness: the round policy's mean per-step loss on the new
    demonstration, before retraining (Table tab:infogain), mean ± s.e. over demonstrations."""
    columns = _columns(results)
    lines = ["| Task | Obs | B | " + " | ".join(LABELS.get(m, m) for m in columns) + " |",
             "|" + "---|" * (3 + len(columns))]
    for setting in results.values():
        cells = [setting["task"], setting["obs"], str(setting["budget"])]
        for m in columns:
            g = setting["methods"].get(m, {}).get("goodness")
            cells.append(f"{g['mean']:.2f}±{g['se']:.2f}" if g and g["n"] else "--")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


BASELINES = frozenset(PAPER_COLUMNS) - {"diseil"}


def strongest(methods: dict[str, Any], pool: str) -> str | None:
    """The method of ``pool`` ("baselines": the paper's comparisons; "controls": every
    other non-DISEIL method) with the highest final mean, or None."""
    names = [m for m in methods if m != "diseil" and ((m in BASELINES) == (pool == "baselines"))]
    return max(names, key=lambda m: (methods[m]["mean"], m)) if names else None


def strongest_comparison(methods: dict[str, Any]) -> str | None:
    """The strongest of the baselines and the controls together."""
    names = [m for m in methods if m != "diseil"]
    return max(names, key=lambda m: (methods[m]["mean"], m)) if names else None


def curve_panels(methods: dict[str, Any]) -> list[tuple[str, list[str]]]:
    """What each learning-curve panel shows (at most 6 curves each): DISEIL with the
    strongest baseline and the strongest control, then the other baselines, then the other
    controls (each with DISEIL for reference). Titles are distinct: a group that needs
    several panels numbers them ("the other controls, 2 of 3")."""
    top_b, top_c = strongest(methods, "baselines"), strongest(methods, "controls")
    head = [m for m in ("diseil", top_b, top_c) if m and m in methods]
    rest_b = [m for m in _columns({"_": {"methods": methods}}) if m in BASELINES and m != top_b]
    rest_c = [m for m in _columns({"_": {"methods": methods}})
              if m not in BASELINES and m not in ("diseil", top_c)]
    panels = [("DISEIL, the strongest baseline and the strongest control", head)]
    for title, rest in (("the other baselines", rest_b), ("the other controls", rest_c)):
        parts = [rest[i:i + 5] for i in range(0, len(rest), 5)]
        for k, part in enumerate(parts, start=1):
            named = f"{title}, {k} of {len(parts)}" if len(parts) > 1 else title
            panels.append((named, ["diseil", *part] if "diseil" in methods else part))
    return [(t, ms) for t, ms in panels if ms]


CURVE_MARKERS = ("o", "s", "^", "D", "v")


def method_styles(methods: dict[str, Any]) -> dict[str, tuple[str, str]]:
    """Each method's (colour, marker), the same in every panel of a figure and no two
    methods alike: DISEIL, the strongest baseline and the strongest control have their
    colours of every figure (and no marker); the others take the remaining colours and
    markers in the table's column order."""
    from diseil_ros.analysis.figures import (DISEIL_COLOUR, OTHER_COLOURS,
                                             STRONGEST_BASELINE_COLOUR, STRONGEST_CONTROL_COLOUR)

    styles = {m: (c, "") for m, c in (("diseil", DISEIL_COLOUR),
                                      (strongest(methods, "baselines"), STRONGEST_BASELINE_COLOUR),
                                      (strongest(methods, "controls"), STRONGEST_CONTROL_COLOUR))
              if m in methods}
    others = [m for m in _columns({"_": {"methods": methods}}) if m not in styles]
    others += sorted(set(methods) - set(styles) - set(others))
    for n, m in enumerate(others):
        styles[m] = (OTHER_COLOURS[n % len(OTHER_COLOURS)],
                     CURVE_MARKERS[(n // len(OTHER_COLOURS)) % len(CURVE_MARKERS)])
    return styles


def learning_curves(results: dict[str, Any], out_dir: Path) -> list[Path]:
    """One figure per setting: panels of at most 6 curves (``curve_panels``), mean ± 1 s.e.
    over seeds, n stated per curve; legends under the axes, clear of the bands."""
    import numpy as np

    from diseil_ros.analysis.figures import pyplot, save_png

    plt = pyplot()
    paths = []
    for setting in results.values():
        methods = setting["methods"]
        panels = curve_panels(methods)
        styles = method_styles(methods)
        fig, axes = plt.subplots(1, len(panels), figsize=(4.3 * len(panels), 4.4), sharey=True,
                                 squeeze=False)
        for ax, (title, names) in zip(axes[0], panels):
            for m in names:
                v = methods[m]
                mean, se = np.asarray(v["mean_curve"]), np.asarray(v["se_curve"])
                x = np.arange(len(mean))
                colour, marker = styles[m]
                style = "-" if m in PAPER_COLUMNS else "--"  # baselines solid, controls dashed
                ax.plot(x, mean, style, color=colour, linewidth=2.4 if m == "diseil" else 1.4,
                        marker=marker or None, markersize=4, markevery=max(1, len(x) // 8),
                        label=f"{LABELS.get(m, m)} (n = {len(v['seeds'])})")
                ax.fill_between(x, mean - se, mean + se, color=colour, alpha=0.15, linewidth=0)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("demonstrations collected")
            ax.xaxis.get_major_locator().set_params(integer=True)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1,
                      frameon=False)
        axes[0][0].set_ylabel("held-out success rate (%)")
        fig.suptitle(f"{setting['task']} ({setting['obs']}), B = {setting['budget']}: mean over "
                     "n seeds; band ±1 s.e. over seeds; solid: baselines, dashed: controls",
                     fontsize=10)
        paths.append(save_png(fig, out_dir / f"curve_{setting['task']}_{setting['obs']}_"
                                            f"B{setting['budget']}.png"))
    return paths


def budget_margins(settings: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per budget: DISEIL's final mean minus the strongest comparison's (baselines and
    controls together), and which that was."""
    out = []
    for s in settings:
        rival = strongest_comparison({m: v for m, v in s["methods"].items()})
        if rival is None or "diseil" not in s["methods"]:
            continue
        out.append({"budget": s["budget"], "rival": rival,
                    "margin": s["methods"]["diseil"]["mean"] - s["methods"][rival]["mean"],
                    "baseline": strongest(s["methods"], "baselines")})
    return out


def budget_figure(results: dict[str, Any], out_dir: Path) -> list[Path]:
    """Final SR against B per (task, obs): DISEIL, the strongest baseline and the strongest
    control (mean ± 1 s.e. over seeds), the other methods as a grey range, and above each
    budget DISEIL's margin over the strongest comparison there, naming it."""
    from diseil_ros.analysis.figures import GREY, pyplot, save_png

    plt = pyplot()
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for setting in results.values():
        groups.setdefault((setting["task"], setting["obs"]), []).append(setting)
    paths = []
    for (task, obs), settings in groups.items():
        settings.sort(key=lambda s: s["budget"])
        if len(settings) < 2 or not all("diseil" in s["methods"] for s in settings):
            continue
        common = set.intersection(*(set(s["methods"]) for s in settings))
        pooled = {m: {"mean": sum(s["methods"][m]["mean"] for s in settings)} for m in common}
        shown = [m for m in ("diseil", strongest(pooled, "baselines"), strongest(pooled, "controls"))
                 if m]
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        budgets = [s["budget"] for s in settings]
        rest = sorted(common - set(shown))
        if rest:
            lows = [min(s["methods"][m]["mean"] for m in rest) for s in settings]
            highs = [max(s["methods"][m]["mean"] for m in rest) for s in settings]
            ax.fill_between(budgets, lows, highs, color=GREY, alpha=0.25, linewidth=0,
                            label=f"range of the other {len(rest)} methods")
        dodge = 0.012 * (budgets[-1] - budgets[0])  # error bars side by side, not on top
        styles = method_styles(pooled)
        for n, m in enumerate(shown):
            ax.errorbar([b + (n - (len(shown) - 1) / 2) * dodge for b in budgets],
                        [s["methods"][m]["mean"] for s in settings],
                        yerr=[s["methods"][m]["se"] for s in settings], marker="o", capsize=3,
                        color=styles[m][0], linewidth=2.2 if m == "diseil" else 1.3,
                        label=f"{LABELS.get(m, m)} (n = {len(settings[0]['methods'][m]['seeds'])})")
        for margin in budget_margins(settings):
            ax.annotate(f"{margin['margin']:+.1f}\nvs {LABELS.get(margin['rival'], margin['rival'])}",
                        (margin["budget"], 1.0), xycoords=("data", "axes fraction"),
                        textcoords="offset points", xytext=(0, 4), ha="center", va="bottom",
                        fontsize=8)
        ax.set_xticks(budgets)
        ax.set_xlabel("budget B (demonstrations)")
        ax.set_ylabel("final held-out success rate (%)")
        ax.set_title(f"{task} ({obs}): mean ± 1 s.e. over seeds\n"
                     "above: DISEIL minus the strongest comparison (baselines and controls)",
                     fontsize=9, pad=30)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
                  frameon=False)
        paths.append(save_png(fig, out_dir / f"budget_{task}_{obs}.png"))
    return paths
