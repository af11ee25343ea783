"""The bench's learning-curve figure: one colour and marker per method across all panels,
no two methods alike, and distinct panel titles."""
from matplotlib.colors import to_hex

from diseil_ros.acquisition import methods_for
from diseil_ros.analysis import figures
from diseil_ros.analysis.report import curve_panels, learning_curves, method_styles


def _setting(names):
    methods = {m: {"mean": 80.0 + i * 0.5, "se": 1.0, "seeds": [0, 1, 2],
                   "mean_curve": [60.0 + i * 0.1 + t for t in range(21)],
                   "se_curve": [1.0] * 21} for i, m in enumerate(names)}
    return {"gridworld/state/B20": {"task": "gridworld", "obs": "state", "budget": 20,
                                    "methods": methods}}


def test_every_method_keeps_one_colour_and_marker_in_every_panel(tmp_path, monkeypatch):
    names = methods_for("gridworld")
    results = _setting(names)
    methods = results["gridworld/state/B20"]["methods"]
    styles = method_styles(methods)
    assert set(styles) == set(names)
    assert len(set(styles.values())) == len(names)  # no two methods alike
    assert styles["diseil"] == (figures.DISEIL_COLOUR, "")
    titles = [t for t, _ in curve_panels(methods)]
    assert len(titles) == len(set(titles)) > 2, titles

    drawn = {}
    real_save = figures.save_png

    def keep_lines(fig, path, dpi=130):
        for ax in fig.axes:
            for line in ax.get_lines():
                label = line.get_label().split(" (n = ")[0]
                drawn.setdefault(label, set()).add((to_hex(line.get_color()), line.get_marker()))
        return real_save(fig, path, dpi)

    monkeypatch.setattr(figures, "save_png", keep_lines)
    (path,) = learning_curves(results, tmp_path)
    assert path.is_file()
    assert len(drawn) == len(names)
    assert all(len(looks) == 1 for looks in drawn.values()), drawn  # the same in every panel
    assert len({next(iter(v)) for v in drawn.values()}) == len(names)
