"""``diseil report BENCH_DIR``: a bench's results beside the paper's (``config/paper/
results.yaml``), and the paper's analyses of its runs where ours provide what each needs:
cluster quality (A13), the cluster count and the small-set transition (A14), the bridged
share (A15), the cost per round (A17) and prescription confidence against improvement.

The tables come from ``results.json``; the analyses from each run under ``runs/``, read
from its round bags when it kept them (a graph bench, or ``diseil run --out``), else from
its ``summary.json`` (an in-process bench keeps only that; purity needs the bags)."""
from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from diseil_ros.core.records import read_summary
from diseil_ros.analysis.bench_analyses import (bridged_share, cost_rows, k_distribution,
                                                 label_purity, confidence_correlations,
                                                 true_cause_purity,
                                                 mean_silhouette)
from diseil_ros.analysis.figures import png_data_uri
from diseil_ros.analysis.html import figure, page, paragraph, table, write_page
from diseil_ros.analysis.report import (LABELS, budget_figure, budget_margins, learning_curves,
                                        _columns)
from diseil_ros.paths import config_dir

SECTIONS = ["overview", "table1", "curves", "budget", "goodness", "ladder", "knockouts", "a11",
            "a13", "a14", "a15", "cost", "confidence"]


def paper_numbers() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load((config_dir() / "paper" / "results.yaml").read_text())
    return data


def _ms(v: dict[str, Any] | None, digits: int = 1) -> str:
    return f"{v['mean']:.{digits}f} ± {v['se']:.{digits}f}" if v else "–"


def _pair(v: list[float] | None, digits: int = 1) -> str:
    return f"{v[0]:.{digits}f} ± {v[1]:.{digits}f}" if v else "–"


def _name(m: str) -> str:
    return LABELS.get(m, m)


@dataclass
class Bench:
    folder: Path
    results: dict[str, Any]
    runs: dict[str, list[dict[str, Any]]] = field(default_factory=dict)  # setting -> summaries
    run_dirs: dict[str, list[Path]] = field(default_factory=dict)  # setting -> runs with bags
    sources: Counter[str] = field(default_factory=Counter)

    @classmethod
    def read(cls, folder: Path) -> Bench:
        from diseil_ros.analysis.aggregate import setting_key
        from diseil_ros.recording.replay import summary_from_run

        bench = cls(folder, json.loads((folder / "results.json").read_text()))
        for run in sorted((folder / "runs").glob("*")) if (folder / "runs").is_dir() else []:
            if any(run.glob("round_*")):
                summary = summary_from_run(run).model_dump(mode="json")
                bench.run_dirs.setdefault(setting_key(summary), []).append(run)
                bench.sources["bags"] += 1
            elif (run / "summary.json").is_file():
                summary = read_summary((run / "summary.json").read_text(), str(run / "summary.json"))
                bench.sources["summary.json"] += 1
            else:
                continue
            bench.runs.setdefault(setting_key(summary), []).append(summary)
        return bench

    def of(self, key: str, method: str) -> list[dict[str, Any]]:
        return [s for s in self.runs.get(key, []) if s["method"] == method]


# the sections computed from the runs' own summaries and bags, not from results.json
FROM_RUNS = ("a13", "a14", "a15", "cost", "confidence")


class BenchReport:
    def __init__(self, folder: Path) -> None:
        self.bench = Bench.read(folder)
        self.paper = paper_numbers()
        self.results = self.bench.results

    def _settings(self) -> list[tuple[str, dict[str, Any]]]:
        return list(self.results.items())

    @staticmethod
    def _where(setting: dict[str, Any]) -> str:
        return f"{setting['task']}/{setting['obs']}"

    def overview(self) -> str:
        rows = [(key, s["budget"], s["d0_size"], f"{s['initial_sr']:.1f}",
                 ", ".join(f"{_name(m)} ({len(v['seeds'])})" for m, v in s["methods"].items()))
                for key, s in self._settings()]
        src = ", ".join(f"{n} from {what}" for what, n in self.bench.sources.items()) or "none"
        return (table(["setting", "B", "|D0|", "Init SR (%)", "methods (seeds)"], rows,
                      text_columns=(0, 4))
                + paragraph(f"Runs read for the analyses: {src}. Our numbers: mean ± s.e. over "
                            "seeds, measured on this machine. The paper's numbers are printed "
                            "as reported (config/paper/results.yaml, with their table).", "note"))

    def table1(self) -> str:
        src = self.paper["table1"]
        out = [paragraph(src["source"], "note")]
        for key, s in self._settings():
            methods = s["methods"]
            paper_row = src["rows"].get(self._where(s), {})
            columns = _columns({key: s})
            extra = [m for m in paper_row.get("methods", {}) if m not in columns]
            columns += extra
            rows = [["ours (mean ± s.e.)", f"{s['initial_sr']:.1f}"]
                    + [_ms(methods.get(m)) for m in columns],
                    ["ours, paired − DISEIL (won/n)", ""]
                    + [(f"{d['mean']:+.1f} ± {d['se']:.1f} ({d['won']}/{d['n']})"
                        if (d := methods.get(m, {}).get("paired_vs_diseil")) else "–")
                       for m in columns],
                    [f"paper (B = {src['budget']})", f"{paper_row['initial_sr']:.1f}"
                     if paper_row else "–"]
                    + [_pair(paper_row.get("methods", {}).get(m)) for m in columns]]
            out.append(f"<h3>{key}</h3>" + table(["", "Init SR"] + [_name(m) for m in columns],
                                                 rows))
            if s["budget"] != src["budget"]:
                out.append(paragraph(f"Our budget is {s['budget']}; the paper's row is at "
                                     f"B = {src['budget']}.", "note"))
        return "\n".join(out)

    def curves(self) -> str:
        paths = learning_curves(self.results, self.bench.folder)
        return "\n".join(figure(png_data_uri(p.read_bytes()),
                                f"{p.stem}: held-out success against demonstrations collected; "
                                "mean over n seeds (n in the legend), band ±1 s.e. over seeds.")
                         for p in paths)

    def budget(self) -> str:
        paths = budget_figure(self.results, self.bench.folder)
        src = self.paper["budget"]
        groups: dict[str, list[dict[str, Any]]] = {}
        for s in self.results.values():
            groups.setdefault(self._where(s), []).append(s)
        rows = []
        for where, settings in groups.items():
            for m in budget_margins(sorted(settings, key=lambda s: s["budget"])):
                rows.append((where, m["budget"], f"{m['margin']:+.1f}", _name(m["rival"]),
                             _name(m["baseline"]) if m["baseline"] else "–",
                             f"{src['mean_margin'].get(m['budget'], float('nan')):+.2f}"
                             if m["budget"] in src["mean_margin"] else "–"))
        body = [figure(png_data_uri(p.read_bytes()), f"{p.stem}: final success against the "
                       "budget; mean ± 1 s.e. over n seeds; grey: the range of the other "
                       "methods' means.") for p in paths]
        body.append(table(["setting", "B", "DISEIL − strongest", "strongest comparison",
                           "strongest baseline", "paper: mean margin over its 3 settings"],
                          rows, text_columns=(0, 3, 4)))
        body.append(paragraph(src["source"] + ". Our 'strongest comparison' includes the "
                              "controls (A2, A3, A8, ...), not only the baselines.", "note"))
        return "\n".join(body)

    def goodness(self) -> str:
        src = self.paper["goodness"]
        rows = []
        for key, s in self._settings():
            paper_row = src["rows"].get(self._where(s), {})
            for m in _columns({key: s}):
                g = s["methods"][m].get("goodness")
                rows.append((key, _name(m), _ms(g, 3) if g and g["n"] else "–",
                             g["n"] if g else 0, _pair(paper_row.get(m), 2)))
        return (table(["setting", "method", "ours (mean ± s.e.)", "n demonstrations", "paper"],
                      rows, text_columns=(0, 1))
                + paragraph(src["source"] + ".", "note"))

    def _versus(self, section: str, names: list[str], paper_values: dict[str, Any],
                paper_is_delta: bool) -> str:
        rows = []
        for key, s in self._settings():
            methods, paper_row = s["methods"], paper_values.get(self._where(s), {})
            for m in names:
                if m not in methods and m not in paper_row:
                    continue
                d = methods.get(m, {}).get("paired_vs_diseil")
                paper_value = paper_row.get(m)
                if paper_value is not None and not paper_is_delta and m != "diseil":
                    paper_delta = f"{paper_value - paper_row.get('diseil', float('nan')):+.1f}"
                elif paper_value is not None and paper_is_delta:
                    paper_delta = f"{paper_value:+.1f}"
                else:
                    paper_delta = "–"
                rows.append((key, _name(m), _ms(methods.get(m)),
                             f"{d['mean']:+.1f} ± {d['se']:.1f} ({d['won']}/{d['n']})" if d else "–",
                             "–" if paper_is_delta or paper_value is None else f"{paper_value:.1f}",
                             paper_delta))
        if not rows:
            return paragraph(f"No run of this bench is one of {', '.join(names)}.")
        return table(["setting", "arm", "ours: final SR", "ours: − DISEIL, paired (won/n)",
                      "paper: final SR", "paper: − DISEIL"], rows, text_columns=(0, 1))

    def ladder(self) -> str:
        src = self.paper["ladder"]
        return (self._versus("ladder", ["a2-random", "a8-fallback", "a3-greedy", "diseil"],
                             src["rows"], False) + paragraph(src["source"] + ".", "note"))

    def knockouts(self) -> str:
        src = self.paper["knockouts"]
        body = self._versus("knockouts", list(src["components"]), src["rows"], True)
        names = "; ".join(f"{_name(m)}: {what}" for m, what in src["components"].items())
        return body + paragraph(f"{src['source']}. Knocked out: {names}.", "note")

    def a11(self) -> str:
        src = self.paper["a11"]
        body = self._versus("a11", list(src["mean_cost"]), {}, True)
        costs = ", ".join(f"{_name(m)} {v:+.1f}" for m, v in src["mean_cost"].items())
        return body + paragraph(f"{src['source']}: {costs}; best fixed k: "
                                f"{src['best_fixed_k']}.", "note")

    def a13(self) -> str:
        src = self.paper["a13"]
        rows = []
        for key, s in self._settings():
            diseil = self.bench.of(key, "diseil")
            sil = mean_silhouette(diseil)
            pur = label_purity(self.bench.run_dirs.get(key, []))
            truth = true_cause_purity(diseil)
            paper_row = src["rows"].get(self._where(s), {})
            rows.append((key, _ms(sil, 3) if sil else "–", sil["n"] if sil else 0,
                         f"{pur.purity:.2f}" if pur else "no labels",
                         f"{pur.causes:.2f}" if pur else "–",
                         f"{truth['purity']:.2f} (chance {truth['chance']:.2f}; "
                         f"{truth['above_chance']:+.3f} ± {truth['above_chance_se']:.3f})"
                         if truth else "no oracle",
                         paper_row.get("silhouette", "–"), paper_row.get("purity", "–"),
                         paper_row.get("causes", "–")))
        return (table(["setting", "ours: silhouette (mean ± s.e. over rounds)", "clustered rounds",
                       "ours: purity", "ours: causes/cluster",
                       "ours: purity against ground truth (chance; difference)",
                       "paper: silhouette",
                       "paper: purity", "paper: causes"], rows)
                + paragraph(src["source"] + ". Our silhouette is that of the chosen k in each "
                            "clustered DISEIL round; purity needs root-cause labels on the "
                            "failures (the reasoning stack's labelling) and the bags. Purity "
                            "against ground truth scores the same modes against the task's "
                            "oracle for causes (GridWorld: tasks/gridworld_causes.py), beside "
                            "the purity of the same cluster sizes with the labels dealt at "
                            "random.", "note"))

    def a14(self) -> str:
        src = self.paper["a14"]
        rows, ks = [], sorted(src["k_share"])
        for key, s in self._settings():
            dist = k_distribution(self.bench.of(key, "diseil"))
            if dist is None:
                continue
            rows.append([key, dist["rounds"], f"{dist['unclustered']:.1f}"]
                        + [f"{dist['k_share'].get(k, 0.0):.1f}" for k in ks]
                        + [src["unclustered_share"].get(self._where(s), "–")])
        rows.append(["paper (pooled, 3 settings)", 308, "–"] + [src["k_share"][k] for k in ks]
                    + ["–"])
        return (table(["setting", "rounds", "ours: never clustered (%)"]
                      + [f"k = {k} (% of clustered)" for k in ks] + ["paper: never clustered (%)"],
                      rows) + paragraph(src["source"] + ".", "note"))

    def a15(self) -> str:
        src = self.paper["a15"]
        rows = []
        for key, s in self._settings():
            share = bridged_share(self.bench.of(key, "diseil"))
            if share is not None:
                rows.append((key, share["rounds"], f"{share['share']:.1f}",
                             src["bridged_share"].get(self._where(s), "–")))
        return (table(["setting", "DISEIL prescriptions", "ours: bridged (%)", "paper: bridged (%)"],
                      rows) + paragraph(src["source"] + ".", "note"))

    def cost(self) -> str:
        src = self.paper["cost"]
        rows = []
        for key, s in self._settings():
            for protocol, row in cost_rows(self.bench.of(key, "diseil"),
                                           self.bench.of(key, "safedagger")):
                paper_row = src["rows"].get(self._where(s), {}) if protocol == "P1" else {}
                rows.append((key, protocol, *row, *(paper_row.get(c, "–") for c in
                                                    ("baseline", "diseil", "shared", "add_on",
                                                     "tokens"))))
        if not rows:
            return paragraph("The cost table needs DISEIL and SafeDAgger runs of one setting.")
        return (table(["setting", "protocol", "ours: SafeDAgger s", "ours: DISEIL s",
                       "ours: shared s", "ours: screening s", "ours: add-on s", "ours: tokens",
                       "paper: SafeDAgger s", "paper: DISEIL s", "paper: shared s",
                       "paper: add-on s", "paper: tokens"], rows, text_columns=(0, 1))
                + paragraph(src["source"] + ". P1: the first round; all: every round, mean over "
                            "runs. Shared = refit + held-out evaluation; add-on = DISEIL's own "
                            "stages (screening rollouts, flagging, partition, prescription, model "
                            "calls) less SafeDAgger's watched rollout in their place, as the paper "
                            "defines it; screening = DISEIL's failure-screening rollouts. "
                            "Seconds on this machine.", "note"))

    def confidence(self) -> str:
        src = self.paper["confidence"]
        rows = []
        for key, s in self._settings():
            corr = confidence_correlations(self.bench.of(key, "diseil"))
            if corr is None:
                continue
            for against, c in corr.items():
                rows.append((key, against, c.n, f"{c.r:.2f}", f"[{c.low:.2f}, {c.high:.2f}]",
                             src["r"].get(self._where(s), "–") if against == "ΔSR" else "–"))
        if not rows:
            return paragraph("No DISEIL run of this bench reported a prescription confidence "
                             "(the reasoning stack did not run), so there is nothing to correlate.")
        return (table(["setting", "against", "prescriptions", "ours: Pearson r", "95 % CI (Fisher z)",
                       "paper: r"], rows, text_columns=(0, 1))
                + paragraph(src["source"] + ".", "note"))

    def html(self) -> str:
        """Every section; those read from the runs (A13-A17, confidence) say they were not
        computed where the folder holds no run summaries (a bench copied without runs/)."""
        heads = {"overview": "Overview", "table1": "Table 1", "curves": "Learning curves",
                 "budget": "Budget", "goodness": "Goodness (Table 2)",
                 "ladder": "Allocation ladder (A2, A3, A8)", "knockouts": "Knockouts",
                 "a11": "A11: fixed cluster counts", "a13": "A13: cluster quality",
                 "a14": "A14: cluster count and small sets", "a15": "A15: bridged share",
                 "cost": "A17: cost per round", "confidence": "Prescription confidence"}
        return page(f"DISEIL bench report: {self.bench.folder.name}",
                    [(sid, heads[sid], self._section(sid)) for sid in SECTIONS])

    def _section(self, sid: str) -> str:
        if sid in FROM_RUNS and not any(self.bench.runs.values()):
            return paragraph(f"Not computed: the runs are not in this folder (no "
                             f"{self.bench.folder.name}/runs/*/summary.json); the tables "
                             "above come from results.json alone.")
        return str(getattr(self, sid)())


def write_bench_report(folder: Path, out: Any = None) -> Path:
    return write_page(BenchReport(Path(folder)).html(), Path(folder), out)

