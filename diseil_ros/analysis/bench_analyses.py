"""The paper's analyses of a bench's runs (``analysis.bench_report`` prints them): each
takes the runs' summaries (or, for purity, their bags) and returns numbers, no HTML."""
from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diseil_ros.analysis.aggregate import mean_se
from diseil_ros.analysis.stats import Correlation, Purity, pearson, purity


def _rounds(runs: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for s in runs for r in s["rounds"]]


def mean_silhouette(runs: Sequence[dict[str, Any]]) -> dict[str, float] | None:
    """The chosen k's mean silhouette over every clustered round (mean ± s.e., n rounds)."""
    values = [r["silhouette"] for r in _rounds(runs) if r.get("clustered")
              and r.get("silhouette") is not None]
    if not values:
        return None
    m, se = mean_se(values)
    return {"mean": m, "se": se, "n": len(values)}


def true_cause_purity(runs: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """A13's purity against the ground-truth causes (``Task.failure_cause``) over every
    clustered round, beside its chance level and their paired difference (mean ± s.e. over
    rounds); None where no round recorded one (no oracle, or summaries from before)."""
    pairs = [(r["cause_purity"], r["cause_purity_chance"]) for r in _rounds(runs)
             if r.get("cause_purity") is not None and r.get("cause_purity_chance") is not None]
    if not pairs:
        return None
    purity_m, purity_se = mean_se([p for p, _ in pairs])
    chance_m, chance_se = mean_se([c for _, c in pairs])
    lift_m, lift_se = mean_se([p - c for p, c in pairs])
    return {"purity": purity_m, "purity_se": purity_se, "chance": chance_m,
            "chance_se": chance_se, "above_chance": lift_m, "above_chance_se": lift_se,
            "n": len(pairs)}


def label_purity(run_dirs: Sequence[Path]) -> Purity | None:
    """A13's purity of every clustered round's modes against the failures' root-cause
    labels, read from the runs' bags (None: no bags, or no labelled failure)."""
    from diseil_ros.recording.replay import read_bag, round_bags

    clusters: list[list[str | None]] = []
    for run in run_dirs:
        for bag_dir in round_bags(run)[1:]:
            bag = read_bag(bag_dir)
            modes, failures = bag.get("/diseil/mode_set"), bag.get("/diseil/failures", [])
            if not modes or not modes[0].clustered:
                continue
            labels = [f.root_cause or None for f in failures]
            clusters += [[labels[i] for i in m.member_indices] for m in modes[0].modes]
    return purity(clusters)


def k_distribution(runs: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """A14: over the rounds that screened failures, the share (%) that never clustered (fewer
    than min_to_cluster failures) and, of the clustered ones, the share choosing each k."""
    rounds = [r for r in _rounds(runs) if r.get("n_failures") is not None]
    if not rounds:
        return None
    clustered = [r["k"] for r in rounds if r.get("clustered")]
    counts = Counter(clustered)
    return {"rounds": len(rounds),
            "unclustered": 100 * (len(rounds) - len(clustered)) / len(rounds),
            "k_share": {k: 100 * n / len(clustered) for k, n in counts.items()} if clustered else {}}


def bridged_share(runs: Sequence[dict[str, Any]]) -> dict[str, float] | None:
    """A15: the share (%) of accepted prescriptions that are BRIDGE."""
    kinds = [r["prescription_kind"] for r in _rounds(runs)]
    if not kinds:
        return None
    return {"rounds": len(kinds), "share": 100 * kinds.count("BRIDGE") / len(kinds)}


def _round_seconds(r: dict[str, Any]) -> float:
    t = r["timings"]
    return t["shared_seconds"] + t["expert_seconds"] + t["rollout_seconds"] + t["method_seconds"]


def _tokens(r: dict[str, Any]) -> int:
    cost = r.get("reasoning") or {}
    return int(cost.get("prompt_tokens", 0)) + int(cost.get("completion_tokens", 0))


def cost_rows(diseil: Sequence[dict[str, Any]], baseline: Sequence[dict[str, Any]]
              ) -> list[tuple[str, tuple[str, ...]]]:
    """A17: (protocol, cells) for P1 (the first round) and for every round: the baseline's
    and DISEIL's round seconds, DISEIL's shared (refit + held-out) and screening seconds,
    the add-on and DISEIL's tokens, means over runs. The add-on is the paper's: every
    DISEIL-specific stage (the screening rollouts, flagging, partition, prescription, model
    calls) less the gate's watched rollout the baseline runs in their place. It is not
    DISEIL's round minus the baseline's, which also counts the gate's own models (SafeDAgger
    refits two safety classifiers a round) and so went negative on GridWorld."""
    if not diseil or not baseline:
        return []
    out: list[tuple[str, tuple[str, ...]]] = []
    for protocol, pick in (("P1", lambda s: s["rounds"][:1]), ("all rounds", lambda s: s["rounds"])):
        ours = [r for s in diseil for r in pick(s)]
        theirs = [r for s in baseline for r in pick(s)]
        if not ours or not theirs:
            continue
        base = sum(map(_round_seconds, theirs)) / len(theirs)
        total = sum(map(_round_seconds, ours)) / len(ours)
        shared = sum(r["timings"]["shared_seconds"] for r in ours) / len(ours)
        screening = sum(r["timings"]["rollout_seconds"] for r in ours) / len(ours)
        tokens = sum(map(_tokens, ours)) / len(ours)
        add_on = (sum(r["timings"]["rollout_seconds"] + r["timings"]["method_seconds"]
                      for r in ours) / len(ours)
                  - sum(r["timings"]["rollout_seconds"] for r in theirs) / len(theirs))
        out.append((protocol, (f"{base:.2f}", f"{total:.2f}", f"{shared:.2f}", f"{screening:.2f}",
                               f"{add_on:+.2f}", f"{tokens:.0f}")))
    return out


def confidence_correlations(runs: Sequence[dict[str, Any]]) -> dict[str, Correlation] | None:
    """Pearson r of each prescription's reported confidence with the round's change in
    held-out success (the paper's ΔSR) and with the demonstration's goodness; None when no
    round reported a confidence."""
    conf, delta, good = [], [], []
    for s in runs:
        before = s["initial_success_rate"]
        for r in s["rounds"]:
            if r.get("confidence") is not None:
                conf.append(float(r["confidence"]))
                delta.append(100 * (r["success_rate"] - before))
                good.append(float(r["goodness"]))
            before = r["success_rate"]
    if not conf:
        return None
    out = {name: c for name, c in (("ΔSR", pearson(conf, delta)), ("goodness", pearson(conf, good)))
           if c is not None}
    return out or None
