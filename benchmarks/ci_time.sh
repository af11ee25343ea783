#!/usr/bin/env bash
# A CI-like run of .ci/run on a clean clone of main, timestamped; pip's cache moved aside.
set -u
rm -rf /tmp/ci_clone && git clone -q /work/main /tmp/ci_clone
[[ -d /root/.cache/pip ]] && mv /root/.cache/pip /root/.cache/pip.aside
cd /tmp/ci_clone
start=$(date +%s)
PYTEST_ADDOPTS="--durations=40" ./.ci/run 2>&1 | while IFS= read -r line; do printf '%5d %s\n' $(( $(date +%s) - start )) "$line"; done
echo "rc=${PIPESTATUS[0]} total=$(( $(date +%s) - start ))s"
[[ -d /root/.cache/pip.aside ]] && { rm -rf /root/.cache/pip; mv /root/.cache/pip.aside /root/.cache/pip; }
