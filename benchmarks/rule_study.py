"""The prescription-rule study's read-out (results/README.md, "Choosing the prescription
rule"): every method paired against DISEIL and against A2 by seed, the protocol's decision,
and what each knockout says about why a uniformly drawn failure does so well.

    .venv/bin/python benchmarks/rule_study.py results/study_gridworld_state_dev

reads the bench folder's ``results.json`` and ``runs/*/summary.json`` and writes
``study.json`` and ``study.md`` beside them. Besides final success it reads, from the
rounds' ground-truth causes (GridWorld's ``Task.failure_cause``):

- purity of the modes against their permutation chance level (A13 without a model);
- how often the cited failure's cause is the round's most common cause (the share a
  uniform draw would cite is the most common cause's share of the round's failures);
- how many distinct causes a run cites over its rounds (variety across rounds);
- the modes' silhouette, over the rounds that clustered;
- for a gate or STAGGER, how often the learner, left to finish the queried episode, failed
  it (the gate's precision), against how often a fresh episode fails (one minus the
  success of the policy the round started from: a gate that ignores failure scores that).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

REFERENCE, CONTROL = "diseil", "a2-random"
KNOCKOUTS = {
    "k-size-sampled": "sampling the mode in proportion to its size",
    "k-uniform-mode": "variety across rounds without the size weighting",
    "k-random-member": "the representative being a poor pick",
    "k-size-random-member": "A2's own draw, made through the modes",
    "a1-no-memory": "the memory (re-targeting a corrected mode)",
}
CANDIDATES = ("r-size-severity", "r-exclude-corrected", "a4-select-representative",
              "a7-rule-no-bridge")


def paired(a: dict[int, float], b: dict[int, float]) -> dict[str, float] | None:
    """a - b over the seeds both ran: mean, s.e., seeds won and lost."""
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        return None
    d = np.array([a[s] - b[s] for s in seeds])
    return {"mean": float(d.mean()), "se": float(d.std(ddof=1) / np.sqrt(len(d))),
            "won": int((d > 0).sum()), "lost": int((d < 0).sum()), "n": len(seeds)}


def final_by_seed(method: dict[str, Any]) -> dict[int, float]:
    return {int(s): float(v) for s, v in zip(method["seeds"], method["per_seed_final"])}


def cause_diagnostics(summaries: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Cited causes against the round's cause mix, and mode purity against chance."""
    modal: list[float] = []
    modal_share: list[float] = []
    distinct: list[float] = []
    purity: list[float] = []
    chance: list[float] = []
    for summary in summaries:
        cited_over_run = set()
        for r in summary["rounds"]:
            causes, cited = r.get("failure_causes"), r.get("cited_causes")
            if causes and cited:
                top = max(causes.values())
                modal.append(float(causes.get(cited[0], 0) == top))
                modal_share.append(top / sum(causes.values()))
                cited_over_run.add(cited[0])
            if r.get("cause_purity") is not None and r.get("cause_purity_chance") is not None:
                purity.append(r["cause_purity"])
                chance.append(r["cause_purity_chance"])
        if cited_over_run:
            distinct.append(float(len(cited_over_run)))
    if not modal:
        return None
    mse = mean_se
    out = {"cites_the_modal_cause": mse(modal), "modal_cause_share": mse(modal_share),
           "distinct_cited_causes_per_run": mse(distinct), "rounds": len(modal)}
    if purity:
        out.update(purity=mse(purity), purity_chance=mse(chance),
                   purity_above_chance=mse([p - c for p, c in zip(purity, chance)]))
    return out


def mean_se(values: list[float]) -> list[float]:
    v = np.asarray(values, float)
    return [float(v.mean()), float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0]


def query_diagnostics(summaries: list[dict[str, Any]]) -> dict[str, Any] | None:
    """A gate's precision against the base failure rate, and where it queries."""
    failed: list[float] = []
    base: list[float] = []
    step: list[float] = []
    for summary in summaries:
        before = [summary["initial_success_rate"]] + [r["success_rate"] for r in summary["rounds"]]
        for r, sr in zip(summary["rounds"], before):
            if r.get("queried_episode_failed") is None:
                continue
            failed.append(float(r["queried_episode_failed"]))
            base.append(1.0 - float(sr))
            step.append(float(r["query_step"]))
    if not failed:
        return None
    return {"queried_episode_failed": mean_se(failed), "fresh_episode_fails": mean_se(base),
            "query_step": mean_se(step), "rounds": len(failed)}


def silhouette(summaries: list[dict[str, Any]]) -> list[float] | None:
    values = [r["silhouette"] for s in summaries for r in s["rounds"]
              if r.get("clustered") and r.get("silhouette") is not None]
    return mean_se(values) if values else None


def summaries_of(folder: Path, method: str) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted((folder / "runs").glob(f"*-{method}-B*-s*/summary.json"))]


def decide(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The protocol's rule: a candidate replaces DISEIL's rule only if ahead of DISEIL beyond
    2 s.e. and not behind A2 beyond 2 s.e.; an explanation holds when its knockout moves
    DISEIL toward A2 by more than 2 s.e. of its paired difference."""
    qualified = []
    for name in CANDIDATES:
        row = rows.get(name)
        if not row or not row["vs_diseil"]:
            continue
        ahead = row["vs_diseil"]["mean"] > 2 * row["vs_diseil"]["se"]
        not_behind = row["vs_a2"] is None or row["vs_a2"]["mean"] > -2 * row["vs_a2"]["se"]
        if ahead and not_behind:
            qualified.append(name)
    chosen = max(qualified, key=lambda m: rows[m]["mean"]) if qualified else REFERENCE
    gap = rows.get(CONTROL, {}).get("vs_diseil")
    explanations = {}
    for name, what in KNOCKOUTS.items():
        d = rows.get(name, {}).get("vs_diseil")
        if d is None or gap is None:
            continue
        toward_a2 = np.sign(gap["mean"]) * d["mean"]
        explanations[name] = {"tests": what, "moves_toward_a2": float(toward_a2),
                              "se": d["se"], "holds": bool(toward_a2 > 2 * d["se"])}
    return {"chosen_rule": chosen, "qualified": qualified, "explanations": explanations}


def study(folder: Path) -> dict[str, Any]:
    settings = json.loads((folder / "results.json").read_text())
    if len(settings) != 1:
        raise SystemExit(f"{folder}: a study bench holds one setting, found {list(settings)}")
    methods = next(iter(settings.values()))["methods"]
    if REFERENCE not in methods:
        raise SystemExit(f"{folder}: no {REFERENCE} runs to pair against")
    ref, control = final_by_seed(methods[REFERENCE]), (
        final_by_seed(methods[CONTROL]) if CONTROL in methods else None)
    rows = {}
    for name, m in methods.items():
        mine = final_by_seed(m)
        runs = summaries_of(folder, name)
        rows[name] = {"mean": m["mean"], "se": m["se"], "n": len(mine),
                      "vs_diseil": None if name == REFERENCE else paired(mine, ref),
                      "vs_a2": None if control is None or name == CONTROL else paired(mine, control),
                      "causes": cause_diagnostics(runs), "silhouette": silhouette(runs),
                      "queries": query_diagnostics(runs)}
    return {"folder": str(folder), "rows": rows, "decision": decide(rows)}


def markdown(result: dict[str, Any]) -> str:
    def pm(d: dict[str, float] | None) -> str:
        return f"{d['mean']:+.1f} ± {d['se']:.1f} ({d['won']}/{d['n']})" if d else ""
    def frac(v: list[float] | None, scale: float = 100.0, digits: int = 0) -> str:
        return f"{v[0] * scale:.{digits}f} ± {v[1] * scale:.{digits}f}" if v else "--"
    lines = ["| method | final SR | minus DISEIL (won) | minus A2 (won) | purity - chance | "
             "cites the modal cause (%) | modal cause's share (%) | distinct causes cited | "
             "silhouette | queried episode failed (%) | a fresh episode fails (%) | query step |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in sorted(result["rows"].items(), key=lambda kv: -kv[1]["mean"]):
        c, q = r["causes"] or {}, r.get("queries") or {}
        lines.append(f"| {name} | {r['mean']:.1f} ± {r['se']:.1f} | {pm(r['vs_diseil'])} | "
                     f"{pm(r['vs_a2'])} | {frac(c.get('purity_above_chance'), 1, 3)} | "
                     f"{frac(c.get('cites_the_modal_cause'))} | {frac(c.get('modal_cause_share'))} | "
                     f"{frac(c.get('distinct_cited_causes_per_run'), 1, 1)} | "
                     f"{frac(r.get('silhouette'), 1, 2)} | {frac(q.get('queried_episode_failed'))} | "
                     f"{frac(q.get('fresh_episode_fails'))} | {frac(q.get('query_step'), 1, 1)} |")
    d = result["decision"]
    lines += ["", f"Decision (protocol): **{d['chosen_rule']}** "
              f"(candidates that qualified: {', '.join(d['qualified']) or 'none'}).", "",
              "| knockout | explanation it tests | moves DISEIL toward A2 (points) | holds |",
              "|---|---|---|---|"]
    for name, e in d["explanations"].items():
        lines.append(f"| {name} | {e['tests']} | {e['moves_toward_a2']:+.1f} ± {e['se']:.1f} | "
                     f"{'yes' if e['holds'] else 'no'} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="a bench folder (results.json, runs/)")
    args = parser.parse_args()
    if not any((args.folder / "runs").glob("*/summary.json")):
        # the cause, silhouette and query columns read the runs: without them the study
        # would be rewritten with those columns empty
        raise SystemExit(f"{args.folder}: not computed: the runs are not in this folder "
                         "(runs/*/summary.json); its study.md stands as it was written")
    result = study(args.folder)
    (args.folder / "study.json").write_text(json.dumps(result, indent=1) + "\n")
    text = markdown(result)
    (args.folder / "study.md").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
