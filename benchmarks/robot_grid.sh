#!/usr/bin/env bash
# The paper's robot grid through the bench harness: Lift, Door, Wipe x state, image x every
# method that applies to a robot task (DISEIL, Diff-DAgger, SafeDAgger, DropoutDAgger and the
# A1/A2/A3/A8/A11 controls), 5 seeds (the paper's robot seeds), B = 20, the full 100
# held-out starts. Resumable: re-running skips finished runs. On a bigger machine set JOBS
# to its core count; on this 2-core CPU it takes days, which is why results/ holds the
# Lift-state slice (see results/README.md).
#
#   JOBS=16 SEEDS=5 BUDGET=20 OUT=results/bench_robot benchmarks/robot_grid.sh [--set KEY=VALUE ...]
set -euo pipefail
cd "$(dirname "$0")/.."
exec .venv/bin/diseil bench --task lift,door,wipe --obs state,image --methods all \
  --seeds "${SEEDS:-5}" --budget "${BUDGET:-20}" --jobs "${JOBS:-$(nproc)}" \
  --out "${OUT:-results/bench_robot}" "$@"
