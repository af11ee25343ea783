"""``diseil report RUN_DIR``: one self-contained HTML page of a run, built from its round
bags alone (summary.json is never read): the held-out curve, each round's failures, modes
and target, the descriptor space, the prescription with every rejected attempt, pictures
of the cited failures and of the demonstration, goodness, eta, timings and the teacher's
time."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from diseil_ros.analysis import run_figures
from diseil_ros.analysis.episodes import RoundBagReader
from diseil_ros.analysis.figures import png_data_uri
from diseil_ros.analysis.html import figure, page, paragraph, table, write_page
from diseil_ros.core.records import RoundRecord
from diseil_ros.reasoning.frames import encode_png, key_states
from diseil_ros.recording.bags import round_bag_path
from diseil_ros.recording.decode import failure
from diseil_ros.recording.replay import Recorded, read_bag, recorded, round_bags
from diseil_ros.tasks import make_task
from diseil_ros.tasks.base import Task

SECTIONS = ["overview", "success", "rounds", "modes", "descriptors", "prescriptions",
            "pictures", "goodness", "eta", "timings", "teacher"]
MAX_CITED_PICTURED = 3  # cited failures pictured per round


def _fmt(value: float | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.{digits}g}"


class RunReport:
    def __init__(self, run_dir: Path) -> None:
        self.run_dir = run_dir
        decoded = {path: read_bag(path) for path in round_bags(run_dir)}  # each bag read once
        self.run: Recorded = recorded(run_dir, decoded.__getitem__)
        self.bags = {r.round: RoundBagReader(run_dir, r.round, decoded[round_bag_path(run_dir, r.round)])
                     for r in self.run.rounds}
        self._task: Task | None = None

    @property
    def task(self) -> Task:
        if self._task is None:
            self._task = make_task(self.run.start.task, cameras=True)
        return self._task

    @property
    def rounds(self) -> list[RoundRecord]:
        return self.run.rounds

    def curve(self) -> list[float]:
        return [self.run.initial_success_rate] + [r.success_rate for r in self.rounds]

    # sections ---------------------------------------------------------------------------
    def overview(self) -> str:
        s, curve = self.run.start, self.curve()
        rows = [("run", s.run_id), ("task / observations", f"{s.task} / {s.obs}"),
                ("method", s.method), ("seed", s.seed),
                ("budget", f"{s.budget} {s.budget_unit}"), ("|D0|", s.d0_size),
                ("held-out episodes", s.heldout_size), ("rounds recorded", len(self.rounds)),
                ("held-out success", f"{100 * curve[0]:.1f} % -> {100 * curve[-1]:.1f} %"),
                ("stopped early", self.run.stopped_early or "no"),
                ("wall time", f"{self.run.elapsed_seconds:.1f} s")]
        return (table(None, rows, text_columns=(0, 1))
                + paragraph(f"Built from the {len(self.bags) + 1} round bags in {self.run_dir} "
                            "alone.", "note"))

    def success(self) -> str:
        return figure(run_figures.success_curve(self.curve(), self.run.start.heldout_size,
                                                self.run.start.method),
                      f"Held-out success rate after each refit (round 0: D0 only). Each point is "
                      f"one evaluation of n = {self.run.start.heldout_size} held-out starts; the "
                      "band is ±1 binomial standard error of that proportion.")

    def _severities(self, r: RoundRecord) -> str:
        mode_set = self.bags[r.round].bag.get("/diseil/mode_set")
        if not mode_set:
            return "–"
        parts = []
        for m in mode_set[0].modes:
            value = m.adjusted_severity if not math.isnan(m.adjusted_severity) else m.mean_peak_loss
            mark = "*" if m.mode_index == mode_set[0].target_mode_index else ""
            parts.append(f"{mark}{m.mode_index}:{value:.3g}")
        return " ".join(parts)

    def round_table(self) -> str:
        head = ["round", "failures (crossed)", "k", "silhouette", "mode sizes", "target",
                "target size", "severity by mode (*target)", "prescription", "SR after (%)"]
        rows = [(r.round, "–" if r.n_failures is None else f"{r.n_failures} ({r.n_crossed})",
                 _fmt(r.k), _fmt(r.silhouette, 2), " ".join(map(str, r.mode_sizes or [])) or "–",
                 _fmt(r.target_mode_index), _fmt(r.target_mode_size), self._severities(r),
                 r.prescription_kind, f"{100 * r.success_rate:.1f}") for r in self.rounds]
        return (table(head, rows, text_columns=(4, 7, 8))
                + paragraph("Severity is the mode's memory-adjusted mean peak loss (eq:target); "
                            "the target is the mode with the highest.", "note"))

    def modes(self) -> str:
        if not any(r.mode_sizes for r in self.rounds):
            return paragraph(f"{self.run.start.method} does not partition failures into modes.")
        return figure(run_figures.mode_chart(self.rounds),
                      "Failure modes found each round, one bar segment per mode (largest first), "
                      "the target mode hatched in vermillion; height is the number of failures.")

    def descriptors(self) -> str:
        parts = []
        for r in self.rounds:
            mode_set = self.bags[r.round].bag.get("/diseil/mode_set")
            if mode_set and mode_set[0].n_failures >= 2:
                parts.append(figure(run_figures.descriptor_scatter(mode_set[0], r.round),
                                    f"Round {r.round}: standardized descriptors on their first "
                                    "two principal axes. Colour: mode; large, outlined: the "
                                    "target mode; star: each mode's representative; ring: the "
                                    "context set S."))
        return "\n".join(parts) or paragraph("No round partitioned two or more failures.")

    def prescriptions(self) -> str:
        out = []
        for r in self.rounds:
            msg = self.bags[r.round].bag["/diseil/prescription"][0]
            facts = [("kind", r.prescription_kind + (" (the fallback rule)"
                                                     if r.prescription_kind == "FALLBACK" else "")),
                     ("prescriber", r.prescriber),
                     ("cited episodes", ", ".join(map(str, r.cited_episode_ids)) or "–"),
                     ("start", "anchor at step " + str(r.anchor_step) if r.anchor_step is not None
                      else "configuration " + " ".join(f"{v:.3g}" for v in r.start_config)),
                     ("confidence", _fmt(r.confidence)), ("why this start", msg.rationale or "–"),
                     ("why this mode", msg.target_reason or "–")]
            out.append(f"<h3>Round {r.round}</h3>" + table(None, facts, text_columns=(0, 1)))
            if r.rejected:
                out.append(table(["attempt", "kind", "cited", "check", "reason"],
                                 [(x.attempt, x.kind or "–", ", ".join(map(str, x.cited)),
                                   x.check, x.reason) for x in r.rejected],
                                 text_columns=(1, 3, 4)))
            else:
                out.append(paragraph("No attempt was rejected.", "note"))
        return "\n".join(out)

    def _thumbs(self, frames: np.ndarray, labels: list[str]) -> str:
        cells = "".join(f'<figure><img src="{png_data_uri(encode_png(f))}" alt="{label}">'
                        f"<figcaption>{label}</figcaption></figure>"
                        for f, label in zip(frames, labels))
        return f'<div class="thumbs">{cells}</div>'

    def pictures(self) -> str:
        out = []
        task = self.task
        for r in self.rounds:
            reader = self.bags[r.round]
            out.append(f"<h3>Round {r.round}</h3>")
            by_id = {int(m.episode_id): m for m in reader.bag.get("/diseil/failures", [])}
            for episode in r.cited_episode_ids[:MAX_CITED_PICTURED]:
                msg = by_id.get(episode)
                if msg is None:
                    continue
                frames = task.render_frames(np.stack(key_states(task, failure(msg))))
                out.append(f"<p>cited failure, episode {episode} (t* = {msg.t_star} of "
                           f"{msg.episode_length})</p>"
                           + self._thumbs(frames, ["start", f"t* = {msg.t_star}", "end"]))
            demo = reader.demonstration(0)
            picks = sorted({0, demo.length // 2, demo.length - 1})
            out.append(f"<p>the demonstration ({demo.length} steps, "
                       f"{'succeeded' if demo.success else 'did not succeed'}, taught by "
                       f"{r.taught_by})</p>"
                       + self._thumbs(task.render_frames(demo.states[picks]),
                                      [f"t = {t}" for t in picks]))
        return "\n".join(out)

    def goodness(self) -> str:
        return figure(run_figures.per_round(self.rounds, {"goodness": [r.goodness for r in self.rounds]},
                                            "goodness of each round's demonstration",
                                            "mean per-step loss"),
                      "Goodness: the round policy's mean per-step loss on the new demonstration, "
                      "before the refit (one value per round, n = 1).")

    def eta(self) -> str:
        after = [b.bag["/diseil/round_report"][0].eta_after for b in self.bags.values()]
        return figure(run_figures.per_round(self.rounds, {"eta used to flag": [r.eta for r in self.rounds],
                                                          "eta after the refit": after},
                                            "flag threshold eta", "eta"),
                      "eta: the threshold a round flagged its failures with, and the one its "
                      "refit recalibrated (the next round's).")

    def timings(self) -> str:
        return figure(run_figures.stacked_timings(self.rounds),
                      "Each round's wall time, stacked by stage (one run, n = 1 per bar).")

    def teacher(self) -> str:
        rows, steps, seconds = [], 0, 0.0
        for r in self.rounds:
            steps += r.expert_steps
            seconds += r.timings.teacher_spent
            rows.append((r.round, r.taught_by, r.expert_steps, steps,
                         f"{r.timings.teacher_seconds:.2f}", f"{seconds:.2f}",
                         f"{r.timings.decision_seconds:.2f}", "yes" if r.expert_success else "no"))
        return table(["round", "taught by", "steps", "steps so far", "teacher s", "teacher s so far",
                      "decision s", "succeeded"], rows, text_columns=(1,))

    def html(self) -> str:
        s = self.run.start
        builders = {"overview": ("Overview", self.overview), "success": ("Held-out success", self.success),
                    "rounds": ("Rounds", self.round_table), "modes": ("Modes by round", self.modes),
                    "descriptors": ("Descriptor space", self.descriptors),
                    "prescriptions": ("Prescriptions", self.prescriptions),
                    "pictures": ("Cited failures and demonstrations", self.pictures),
                    "goodness": ("Goodness", self.goodness), "eta": ("eta", self.eta),
                    "timings": ("Timings", self.timings), "teacher": ("Teacher", self.teacher)}
        sections = []
        for sid in SECTIONS:
            head, build = builders[sid]
            body = build() if self.rounds or sid == "overview" else paragraph("No round finished.")
            sections.append((sid, head, body))
        return page(f"DISEIL run report: {s.task} ({s.obs}), {s.method}, seed {s.seed}", sections)


def write_run_report(run_dir: Path, out: Any = None) -> Path:
    return write_page(RunReport(Path(run_dir)).html(), Path(run_dir), out)
