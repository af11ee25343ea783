"""Per-round cost of the reasoning stack with the small test model on this machine.

Runs GridWorld (state and/or image) in process, once with the deterministic prescriber
(`diseil`) and once with the reasoning stack (`diseil-llm`, SmolLM2-135M on llama.cpp's
server, 2 threads, text-only so `use_vlm` is off), same seed, and records per round the
model calls, prompt and completion tokens, model seconds, and the add-on wall time (the
DISEIL-specific time of the reasoning run minus that of the deterministic run). Also
reports how the small model's proposals fared in the loop (accepted kind, rejections by
check, fallbacks) and A6's fallback rate.

    .venv/bin/python benchmarks/reasoning_cost.py [--budget 5] [--obs state image] [--seed 0]
"""
from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import numpy as np

from diseil_ros.config import load_config
from diseil_ros.reasoning.local_server import MODEL_ALIAS, LocalModelServer
from diseil_ros.runner.in_process import run_in_process


def run(method: str, obs: str, budget: int, seed: int, reasoning: dict) -> dict:
    cfg = load_config(overrides={"method": method, "obs": obs, "budget": budget, "seed": seed,
                                 "reasoning": reasoning})
    start = time.perf_counter()
    summary = run_in_process(cfg, progress=False).model_dump(mode="json")
    summary["process_seconds"] = time.perf_counter() - start
    return summary


def setting(obs: str, budget: int, seed: int, reasoning: dict) -> dict:
    base = run("diseil", obs, budget, seed, reasoning)
    llm = run("diseil-llm", obs, budget, seed, reasoning)
    a6 = run("a6-no-constraints", obs, budget, seed, reasoning)
    rounds = []
    for b, r in zip(base["rounds"], llm["rounds"]):  # the runs diverge after round 1
        rounds.append({"calls": r["reasoning"]["calls"],
                       "prompt_tokens": r["reasoning"]["prompt_tokens"],
                       "completion_tokens": r["reasoning"]["completion_tokens"],
                       "model_seconds": r["reasoning"]["model_seconds"],
                       "addon_seconds": r["timings"]["method_seconds"] - b["timings"]["method_seconds"],
                       "kind": r["prescription_kind"], "rejected": [x["check"] for x in r["rejected"]],
                       "confidence": r["confidence"], "label": r["target_mode_label"]})

    def mean(key: str) -> float:
        return float(np.mean([r[key] for r in rounds]))

    def fallback_rate(summary: dict) -> float:
        return float(np.mean([r["prescription_kind"] == "FALLBACK" for r in summary["rounds"]]))

    return {
        "obs": obs, "budget": budget, "seed": seed, "rounds": rounds,
        "mean_calls": mean("calls"), "mean_tokens": mean("prompt_tokens") + mean("completion_tokens"),
        "mean_prompt_tokens": mean("prompt_tokens"), "mean_completion_tokens": mean("completion_tokens"),
        "mean_model_seconds": mean("model_seconds"), "mean_addon_seconds": mean("addon_seconds"),
        "deterministic_method_seconds": float(np.mean([r["timings"]["method_seconds"] for r in base["rounds"]])),
        "kinds": dict(Counter(r["kind"] for r in rounds)),
        "rejections": dict(Counter(c for r in rounds for c in r["rejected"])),
        "fallback_rate_diseil_llm": fallback_rate(llm), "fallback_rate_a6": fallback_rate(a6),
        "a6_rejections": dict(Counter(x["check"] for r in a6["rounds"] for x in r["rejected"])),
        "final_sr": {"diseil": base["final_success_rate"], "diseil-llm": llm["final_success_rate"],
                     "a6-no-constraints": a6["final_success_rate"]},
        "process_seconds": {"diseil": base["process_seconds"], "diseil-llm": llm["process_seconds"],
                            "a6-no-constraints": a6["process_seconds"]},
    }


def markdown(rows: list[dict]) -> str:
    lines = ["| obs | rounds | calls / round | tokens / round (prompt + completion) | model s / round "
             "| add-on s / round | accepted kinds | rejections | fallback rate (llm / A6) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['obs']} | {r['budget']} | {r['mean_calls']:.1f} | {r['mean_tokens']:.0f} "
            f"({r['mean_prompt_tokens']:.0f} + {r['mean_completion_tokens']:.0f}) | "
            f"{r['mean_model_seconds']:.1f} | {r['mean_addon_seconds']:.1f} | {r['kinds']} | "
            f"{r['rejections']} | {r['fallback_rate_diseil_llm']:.2f} / {r['fallback_rate_a6']:.2f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--budget", type=int, default=5)
    parser.add_argument("--obs", nargs="+", default=["state", "image"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/reasoning_cost")
    args = parser.parse_args()
    with LocalModelServer() as url:
        reasoning = {"base_url": url, "server": "llama_cpp", "pm_model": MODEL_ALIAS,
                     "vlm_model": MODEL_ALIAS, "use_vlm": False}
        rows = [setting(obs, args.budget, args.seed, reasoning) for obs in args.obs]
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps(rows, indent=2) + "\n")
    out.with_suffix(".md").write_text(markdown(rows))
    print(markdown(rows))


if __name__ == "__main__":
    main()
