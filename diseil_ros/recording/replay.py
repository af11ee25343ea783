"""Rebuild a run's summary from its bags alone.

Decoding uses mcap_ros2 and the schemas embedded in each bag (no ROS build needed). It
also copes with what rosbags' CDR reader rejects (empty float64[] at an offset of 4 mod 8).
The coordinator writes its own summary.json with this same function, from the same bag
files, so a replay reproduces the live summary exactly.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from diseil_ros.config import unwrap_ros_parameters, validate_config
from diseil_ros.reasoning.stack import reasoning_summary


def read_bag(bag_dir: str | Path) -> dict[str, list[Any]]:
    """{topic: [decoded message, ...]} in log order, for every .mcap file of one bag."""
    out: dict[str, list[Any]] = {}
    files = sorted(Path(bag_dir).glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {bag_dir}")
    for path in files:
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, decoded in reader.iter_decoded_messages():
                out.setdefault(channel.topic, []).append(decoded)
    return out


def round_bags(run_dir: str | Path) -> list[Path]:
    bags = sorted(p for p in Path(run_dir).glob("round_*") if p.is_dir())
    if not bags:
        raise FileNotFoundError(f"{run_dir} holds no round bags")
    return bags


def _nan_none(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def _one(bag: dict[str, list[Any]], topic: str, where: Path):
    items = bag.get(topic, [])
    if len(items) != 1:
        raise ValueError(f"{where}: expected one message on {topic}, found {len(items)}")
    return items[0]


def _round(bag: dict[str, list[Any]], where: Path) -> dict[str, Any]:
    report = _one(bag, "/diseil/round_report", where)
    modes = _one(bag, "/diseil/mode_set", where)
    pres = _one(bag, "/diseil/prescription", where)
    demo = _one(bag, "/diseil/demonstration", where)
    evaluation = _one(bag, "/diseil/evaluation", where)
    failures = bag.get("/diseil/failures", [])
    by_index = {m.mode_index: m for m in modes.modes}
    target = by_index[modes.target_mode_index]
    return {
        "round": report.round_index,
        "n_failures": len(failures),
        "n_crossed": int(sum(bool(f.crossed) for f in failures)),
        "k": modes.k,
        "clustered": bool(modes.clustered),
        "silhouette": _nan_none(modes.silhouette) if modes.clustered else None,
        "mode_sizes": [len(m.member_indices) for m in modes.modes],
        "largest_mode_size": len(by_index[modes.largest_mode_index].member_indices),
        "target_mode_index": target.mode_index,
        "target_mode_size": len(target.member_indices),
        "target_mean_peak_loss": target.mean_peak_loss,
        "target_adjusted_severity": _nan_none(target.adjusted_severity),
        "context_episode_ids": list(modes.context_episode_ids),
        "prescription_kind": pres.kind,
        "prescriber": pres.prescriber,
        "cited_episode_ids": list(pres.cited_episode_ids),
        "start_config": [float(v) for v in pres.config],
        "anchor_step": pres.anchor_step if pres.from_anchor else None,
        "confidence": None if pres.confidence < 0 else pres.confidence,
        "target_mode_label": pres.target_label or None,
        "rejected": [{"attempt": r.attempt, "check": r.check, "reason": r.reason,
                      "kind": r.kind or None, "cited": list(r.cited_episode_ids)}
                     for r in pres.rejected],
        "reasoning": reasoning_summary(bag.get("/diseil/reasoning_calls", [])),
        "eta": report.eta,
        "goodness": report.goodness,
        "expert_steps": demo.expert_steps,
        "expert_success": bool(demo.success),
        "success_rate": evaluation.success_rate,
        "timings": {"shared_seconds": report.shared_seconds, "fit_seconds": report.fit_seconds,
                    "expert_seconds": report.expert_seconds,
                    "rollout_seconds": report.rollout_seconds,
                    "method_seconds": report.method_seconds},
    }


class ReadAhead:
    """Round bags decoded ahead of the summary, with ``read_bag`` itself: a coordinator
    decodes each finished round while it waits for the next fit, and the summary at the end
    of the run then decodes only the last round (0.2 s less at the end of a B = 20 run)."""

    def __init__(self) -> None:
        self._decoded: dict[Path, dict[str, list[Any]]] = {}

    def prefetch(self, bag_dir: str | Path) -> None:
        path = Path(bag_dir)
        if path not in self._decoded and path.is_dir():
            self._decoded[path] = read_bag(path)

    def __call__(self, bag_dir: str | Path) -> dict[str, list[Any]]:
        path = Path(bag_dir)
        return self._decoded.pop(path) if path in self._decoded else read_bag(path)


def summary_from_run(run_dir: str | Path,
                     read: Callable[[Path], dict[str, list[Any]]] = read_bag) -> dict[str, Any]:
    """The run's summary from its round bags, each decoded by ``read`` (read_bag, or a
    ReadAhead that holds some already)."""
    bags = round_bags(run_dir)
    first = read(bags[0])
    info = _one(first, "/diseil/run_info", bags[0])
    initial = _one(first, "/diseil/evaluation", bags[0])
    initial_report = _one(first, "/diseil/round_report", bags[0])
    curve = [initial.success_rate]
    rounds: list[dict[str, Any]] = []
    stopped_early = None
    last_report = initial_report
    for path in bags[1:]:
        bag = read(path)
        report = _one(bag, "/diseil/round_report", path)
        last_report = report
        if report.stopped:
            stopped_early = report.stop_reason
            continue
        rounds.append(_round(bag, path))
        curve.append(rounds[-1]["success_rate"])
    cfg = validate_config(unwrap_ros_parameters(yaml.safe_load(info.config_yaml)), "run_info config")
    expert_steps = [r["expert_steps"] for r in rounds]
    return {
        "task": info.task, "obs": info.obs, "method": info.method, "seed": info.seed,
        "budget": info.budget, "d0_size": info.d0_size,
        "initial_success_rate": curve[0], "final_success_rate": curve[-1],
        "success_curve": curve,
        "demonstrations_used": len(rounds), "expert_steps": expert_steps,
        "total_expert_steps": sum(expert_steps),
        "stopped_early": stopped_early,
        "heldout_size": info.heldout_size,
        "rounds": rounds,
        "initial_shared_seconds": initial_report.shared_seconds,
        "wall_seconds": last_report.run_elapsed_seconds,
        "config": cfg.model_dump(),
        "versions": dict(zip(info.package_names, info.package_versions)),
        "run_id": info.run_id,
    }
