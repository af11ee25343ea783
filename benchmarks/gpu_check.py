"""The GPU check (issue 25), for a machine with one CUDA GPU and ~16 cores: a Lift state run
at B = 2 with policy.device cuda and with cpu (each round's shared cost: refit + held-out),
and a 16-process GridWorld bench slice. Writes results/gpu_check.json and .md.

    benchmarks/gpu_check.sh          (what to run on the lent machine: under 8 minutes)

Runs as far as the machine allows: without CUDA it records that and times the CPU alone.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from diseil_ros.config import load_config
from diseil_ros.runner.in_process import run_in_process

RESULTS = Path(__file__).resolve().parents[1] / "results"


def lift_run(device: str) -> dict:
    cfg = load_config(task="lift", overrides={"budget": 2, "seed": 0,
                                              "policy": {"device": device}})
    t0 = time.perf_counter()
    summary = run_in_process(cfg, progress=False).model_dump(mode="json")
    return {"device": device, "wall_s": round(time.perf_counter() - t0, 1),
            "success_curve": summary["success_curve"],
            "initial_shared_s": round(summary["initial_shared_seconds"], 2),
            "round_shared_s": [round(r["timings"]["shared_seconds"], 2) for r in summary["rounds"]],
            "round_fit_s": [round(r["timings"]["fit_seconds"], 2) for r in summary["rounds"]]}


def bench_slice(jobs: int) -> dict:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "diseil_ros.cli", "bench", "--task", "gridworld",
                               "--obs", "state", "--methods", "diseil,a2-random", "--seeds", str(jobs // 2),
                               "--budget", "5", "--jobs", str(jobs), "--out", out],
                              capture_output=True, text=True)
        return {"jobs": jobs, "runs": 2 * (jobs // 2), "ok": done.returncode == 0,
                "wall_s": round(time.perf_counter() - t0, 1), "stderr_tail": done.stderr[-400:]}


def main() -> int:
    cuda = torch.cuda.is_available()
    record = {"date": time.strftime("%Y-%m-%d %H:%M"), "host": platform.node(),
              "cpus": os.cpu_count(), "torch": torch.__version__, "cuda": cuda,
              "gpu": torch.cuda.get_device_name(0) if cuda else None, "lift": []}
    for device in (["cuda"] if cuda else []) + ["cpu"]:
        record["lift"].append(lift_run(device))
        print(json.dumps(record["lift"][-1]), flush=True)
    record["bench"] = bench_slice(min(16, os.cpu_count() or 2))
    print(json.dumps(record["bench"]), flush=True)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "gpu_check.json").write_text(json.dumps(record, indent=2) + "\n")
    lines = [f"# GPU check ({record['date']}, {record['gpu'] or 'no CUDA device'}, "
             f"{record['cpus']} CPUs, torch {record['torch']})", "",
             "Command: `benchmarks/gpu_check.sh`", "",
             "| Lift state, B = 2 | wall (s) | initial shared (s) | per-round shared (s) | per-round fit (s) | SR curve |",
             "|---|---|---|---|---|---|"]
    for run in record["lift"]:
        lines.append(f"| {run['device']} | {run['wall_s']} | {run['initial_shared_s']} | "
                     f"{run['round_shared_s']} | {run['round_fit_s']} | {run['success_curve']} |")
    b = record["bench"]
    lines += ["", f"Bench slice: {b['runs']} GridWorld runs (B = 5) on {b['jobs']} processes: "
              f"{b['wall_s']} s ({'ok' if b['ok'] else 'failed'})."]
    (RESULTS / "gpu_check.md").write_text("\n".join(lines) + "\n")
    return 0 if b["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
