"""The run report's mode chart: every colour it draws is in its legend, and its count axis
has whole-number ticks."""
from types import SimpleNamespace

from matplotlib.colors import to_hex

from diseil_ros.analysis import run_figures


def test_the_mode_chart_explains_every_colour_and_counts_in_whole_numbers(monkeypatch):
    seen = {}

    def keep(fig, dpi=130):
        (ax,) = fig.axes
        seen["bars"] = {to_hex(p.get_facecolor()) for p in ax.patches}
        seen["legend"] = {to_hex(h.get_facecolor()) for h in ax.get_legend().get_patches()}
        seen["yticks"] = list(ax.get_yticks())
        return "data:"

    monkeypatch.setattr(run_figures, "data_uri", keep)
    rounds = [SimpleNamespace(round=1, mode_sizes=[1, 2, 1], target_mode_index=1),
              SimpleNamespace(round=2, mode_sizes=[3, 1, 1, 1, 1, 1, 1, 1], target_mode_index=0),
              SimpleNamespace(round=3, mode_sizes=None, target_mode_index=None)]
    run_figures.mode_chart(rounds)
    assert seen["bars"] and seen["bars"] <= seen["legend"], seen
    assert all(float(t).is_integer() for t in seen["yticks"]), seen["yticks"]
