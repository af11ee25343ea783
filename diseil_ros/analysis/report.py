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


def _pyplot():
    """matplotlib's pyplot on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, ax, path: Path) -> Path:
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def learning_curves(results: dict[str, Any], out_dir: Path) -> list[Path]:
    import numpy as np

    plt = _pyplot()
    paths = []
    for key, setting in results.items():
        fig, ax = plt.subplots(figsize=(7, 4.5))
        colours = plt.get_cmap("tab20").colors
        for n, m in enumerate(_columns({key: setting})):
            v = setting["methods"][m]
            mean, se = np.asarray(v["mean_curve"]), np.asarray(v["se_curve"])
            x = np.arange(len(mean))
            style = "-" if m in PAPER_COLUMNS else "--"  # baselines solid, controls dashed
            colour = "black" if m == "diseil" else colours[n % len(colours)]
            ax.plot(x, mean, style, color=colour, label=LABELS.get(m, m),
                    linewidth=2.4 if m == "diseil" else 1.1)
            ax.fill_between(x, mean - se, mean + se, color=colour, alpha=0.12)
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_xlabel("demonstrations collected")
        ax.set_ylabel("held-out success rate (%)")
        ax.set_title(f"{setting['task']} ({setting['obs']}), B = {setting['budget']}")
        ax.legend(fontsize=7, ncol=2)
        paths.append(_save(plt, fig, ax, out_dir / f"curve_{setting['task']}_{setting['obs']}_"
                                              f"B{setting['budget']}.png"))
    return paths


def budget_figure(results: dict[str, Any], out_dir: Path) -> list[Path]:
    """Final SR against B per (task, obs) with DISEIL's margin over the strongest baseline."""
    plt = _pyplot()
    baselines = {"safedagger", "dropoutdagger", "ensembledagger", "thriftydagger", "stagger",
                 "diffdagger"}
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for setting in results.values():
        groups.setdefault((setting["task"], setting["obs"]), []).append(setting)
    paths = []
    for (task, obs), settings in groups.items():
        settings.sort(key=lambda s: s["budget"])
        if len(settings) < 2 or not all("diseil" in s["methods"] for s in settings):
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        budgets = [s["budget"] for s in settings]
        for m in _columns({str(i): s for i, s in enumerate(settings)}):
            if all(m in s["methods"] for s in settings):
                ax.errorbar(budgets, [s["methods"][m]["mean"] for s in settings],
                            yerr=[s["methods"][m]["se"] for s in settings], marker="o",
                            capsize=3, label=LABELS.get(m, m),
                            linewidth=2.2 if m == "diseil" else 1.0)
        for s in settings:
            rivals = [v["mean"] for m, v in s["methods"].items() if m in baselines]
            if rivals:
                margin = s["methods"]["diseil"]["mean"] - max(rivals)
                ax.annotate(f"{margin:+.1f}", (s["budget"], s["methods"]["diseil"]["mean"]),
                            textcoords="offset points", xytext=(0, 8), ha="center", fontsize=8)
        ax.set_xticks(budgets)
        ax.set_xlabel("budget B (demonstrations)")
        ax.set_ylabel("final held-out success rate (%)")
        ax.set_title(f"{task} ({obs}): DISEIL's margin over the strongest baseline")
        ax.legend(fontsize=7)
        paths.append(_save(plt, fig, ax, out_dir / f"budget_{task}_{obs}.png"))
    return paths
