#!/usr/bin/env bash
# How long CI takes: .ci/run on a clean clone of this checkout's HEAD, each output line
# stamped with the seconds since the start, pip's cache moved aside for the run (a CI
# machine starts without one) and put back after. Writes nothing into the checkout.
#   benchmarks/ci_time.sh [CLONE_DIR]      (default /tmp/ci_clone; replaced)
set -u
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CLONE="${1:-/tmp/ci_clone}"
CACHE="${XDG_CACHE_HOME:-$HOME/.cache}/pip"
rm -rf "$CLONE" && git clone -q "$ROOT" "$CLONE"
[[ -d "$CACHE" ]] && mv "$CACHE" "$CACHE.aside"
cd "$CLONE"
start=$(date +%s)
PYTEST_ADDOPTS="--durations=40" ./.ci/run 2>&1 | while IFS= read -r line; do
  printf '%5d %s\n' $(( $(date +%s) - start )) "$line"
done
echo "rc=${PIPESTATUS[0]} total=$(( $(date +%s) - start ))s"
[[ -d "$CACHE.aside" ]] && { rm -rf "$CACHE"; mv "$CACHE.aside" "$CACHE"; }
