"""Per-setting aggregation of run summaries, with the fairness checks built in."""
from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np


class UnfairComparison(AssertionError):
    pass


def mean_se(values) -> tuple[float, float]:
    arr = np.asarray(list(values), float)
    if arr.size == 0:
        return float("nan"), float("nan")
    se = float(arr.std(ddof=1) / np.sqrt(arr.size)) if arr.size > 1 else 0.0
    return float(arr.mean()), se


def paired(a: dict[str, Any], b: dict[str, Any]) -> dict[str, float] | None:
    """Method a minus method b on the seeds both ran (their ``per_seed_final``): the mean
    difference in points, its s.e., and the seeds a won, lost and tied; None with no
    shared seed."""
    b_by_seed = dict(zip(b["seeds"], b["per_seed_final"]))
    diffs = [va - b_by_seed[seed] for seed, va in zip(a["seeds"], a["per_seed_final"])
             if seed in b_by_seed]
    if not diffs:
        return None
    m, se = mean_se(diffs)
    return {"mean": m, "se": se, "won": sum(d > 0 for d in diffs),
            "lost": sum(d < 0 for d in diffs), "n": len(diffs)}


def ahead_of_all(name: str, methods: dict[str, dict[str, Any]]) -> bool:
    """Whether ``name`` leads every other method, paired, by more than 2 s.e. (the only
    sense in which a table calls a method best)."""
    for other, stats in methods.items():
        if other == name:
            continue
        d = paired(methods[name], stats)
        if d is None or d["n"] < 2 or not d["mean"] > 2 * d["se"] or d["won"] < 1:
            return False
    return len(methods) > 1


def _mean_known(values) -> float | None:
    """Mean of the values that were recorded (gated methods do not count failures)."""
    known = [v for v in values if v is not None]
    return float(np.mean(known)) if known else None


def setting_key(summary: dict[str, Any]) -> str:
    unit = summary.get("budget_unit", "demonstrations")
    suffix = "" if unit == "demonstrations" else f" {unit}"
    return f"{summary['task']}/{summary['obs']}/B{summary['budget']}{suffix}"


def teacher_spent(round_: dict[str, Any]) -> float:
    """A round's teacher seconds as the budget spends them (RoundTimings.teacher_spent)."""
    return float(round_["timings"]["teacher_seconds"] + round_["timings"].get("declined_seconds", 0.0))


def spent(summary: dict[str, Any]) -> float:
    """What a run spent of its budget, in the budget's unit (core.budget)."""
    unit = summary.get("budget_unit", "demonstrations")
    if unit == "expert_steps":
        return float(summary["total_expert_steps"])
    if unit == "teacher_seconds":
        return float(sum(teacher_spent(r) for r in summary["rounds"]))
    return float(summary["demonstrations_used"])


def check_budget_spent(s: dict[str, Any]) -> None:
    """A run that did not stop early spent its budget: exactly, in demonstrations or expert
    steps; in teacher seconds, at least B, and by no more than its last demonstration."""
    unit, used = s.get("budget_unit", "demonstrations"), spent(s)
    if unit == "teacher_seconds":
        last = teacher_spent(s["rounds"][-1]) if s["rounds"] else 0.0
        fair = s["budget"] <= used < s["budget"] + last + 1e-9 or (s["budget"] == 0 == used)
    else:
        fair = used == s["budget"]
    if not fair:
        raise UnfairComparison(f"{s['method']} seed {s['seed']} spent {used:g} of {s['budget']} "
                               f"{unit} without a recorded early stop")


def check_fairness(runs: list[dict[str, Any]]) -> None:
    """Same D0, held-out set, expert, policy and budget unit per seed; the budget spent
    (``check_budget_spent``) or a recorded early stop."""
    by_seed: dict[int, set[tuple]] = defaultdict(set)
    heldout = set()
    units = {s.get("budget_unit", "demonstrations") for s in runs}
    if len(units) != 1:
        raise UnfairComparison(f"runs of one setting count their budget in {sorted(units)}")
    for s in runs:
        f = s["fairness"]
        by_seed[s["seed"]].add((f["d0_sha"], f["expert"], f["policy"], s["d0_size"]))
        heldout.add(f["heldout_sha"])
        if not s["stopped_early"]:
            check_budget_spent(s)
    if len(heldout) != 1:
        raise UnfairComparison(f"runs of one setting used {len(heldout)} different held-out sets")
    for seed, seen in by_seed.items():
        if len(seen) != 1:
            raise UnfairComparison(f"seed {seed}: methods differ in D0, expert or policy: {sorted(seen)}")


def aggregate(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """{setting: {"d0_size", "initial_sr", "methods": {method: stats}}}."""
    settings: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for s in summaries:
        settings[setting_key(s)].append(s)
    out: dict[str, Any] = {}
    for key, runs in sorted(settings.items()):
        check_fairness(runs)
        methods: dict[str, Any] = {}
        by_method: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for s in runs:
            by_method[s["method"]].append(s)
        for method, group in sorted(by_method.items()):
            group.sort(key=lambda s: s["seed"])
            finals = [100 * s["final_success_rate"] for s in group]
            curves = [np.asarray(s["success_curve"], float) * 100 for s in group]
            length = max(len(c) for c in curves)
            padded = np.array([np.pad(c, (0, length - len(c)), mode="edge") for c in curves])
            goodness = [r["goodness"] for s in group for r in s["rounds"]]
            m, se = mean_se(finals)
            g, gse = mean_se(goodness)
            methods[method] = {
                "seeds": [s["seed"] for s in group], "per_seed_final": finals,
                "mean": m, "se": se,
                "mean_curve": padded.mean(axis=0).tolist(),
                "se_curve": (padded.std(axis=0, ddof=1) / np.sqrt(len(group))).tolist()
                if len(group) > 1 else [0.0] * length,
                "goodness": {"mean": g, "se": gse, "n": len(goodness)},
                "stopped_early": sum(1 for s in group if s["stopped_early"]),
                "failures_per_round": _mean_known(r.get("n_failures") for s in group
                                                  for r in s["rounds"]),
                "wall_seconds": float(np.mean([s["wall_seconds"] for s in group])),
                "expert_steps": dict(zip(("mean", "se"), mean_se(
                    [float(s["total_expert_steps"]) for s in group]))),
                "demonstrations": float(np.mean([s["demonstrations_used"] for s in group])),
            }
        if "diseil" in methods:
            for method, stats in methods.items():
                if method != "diseil":
                    stats["paired_vs_diseil"] = paired(stats, methods["diseil"])
        first = runs[0]
        out[key] = {"task": first["task"], "obs": first["obs"], "budget": first["budget"],
                    "budget_unit": first.get("budget_unit", "demonstrations"),
                    "d0_size": first["d0_size"],
                    "commits": sorted({s.get("versions", {}).get("diseil_ros", "not recorded")
                                       for s in runs}),
                    "initial_sr": mean_se([100 * s["initial_success_rate"] for s in runs])[0],
                    "methods": methods}
    return out
