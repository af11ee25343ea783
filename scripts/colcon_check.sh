#!/usr/bin/env bash
# The package as a ROS user builds it (run by .ci/run after the test suite): a `git archive`
# copy in a fresh colcon workspace, built with colcon (from PyPI, in a scratch venv) against
# the ROS of .venv/ (scripts/setup.sh), `colcon test` on a fast part of the suite, then a
# short run of the colcon-installed coordinator, the executable `ros2 run` would start.
#
#   scripts/colcon_check.sh [WORKSPACE]      (default: build/colcon in this checkout, replaced)
#   COLCON_TESTS='pytest_(core|constraints)'  the ctest names to run (-R); one per test folder
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
WS="${1:-$ROOT/build/colcon}"
mkdir -p "$WS"; WS="$(cd "$WS" && pwd)"
TESTS="${COLCON_TESTS:-pytest_(core|constraints|config)}"
log() { printf '[colcon] %s\n' "$*" >&2; }

[[ -x "$VENV/bin/python" ]] || { log "run scripts/setup.sh first"; exit 1; }
rm -rf "$WS/src" "$WS/build" "$WS/install" "$WS/log" "$WS/run"
mkdir -p "$WS/src/diseil_ros"
# the committed tree, as a clone would hold it (the work tree's changes stay out)
git -C "$ROOT" archive HEAD | tar -x -C "$WS/src/diseil_ros"

if [[ ! -x "$WS/colcon-venv/bin/colcon" ]]; then
  log "installing colcon into $WS/colcon-venv"
  python3 -m venv "$WS/colcon-venv"
  "$WS/colcon-venv/bin/python" -m pip --disable-pip-version-check -q install \
    colcon-core==0.21.3 colcon-cmake==0.2.30 colcon-ros==0.5.0 colcon-test-result==0.3.8 \
    2>&1 | { grep -v "^WARNING: Location 'file://" || true; }
fi
COLCON="$WS/colcon-venv/bin/colcon"

# the ROS underlay is the venv's wheel ROS (no /opt/ros here)
export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
export PATH="$VENV/bin:$PATH"
cd "$WS"
# rosidl's typesupport libraries are most of the build; with ccache (scripts/setup.sh installs
# it) a check in any clone reuses what an earlier one compiled: paths under the checkout
# (the workspace and .venv/, whose headers every compile includes) are hashed relative to it
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
log "colcon build (about 3 min; under a minute with ccache's earlier results)"
SECONDS=0
# rosidl writes some includes in set order: one hash seed, the same generated sources
CCACHE_BASEDIR="$ROOT" CCACHE_NOHASHDIR=1 PYTHONHASHSEED=0 "$COLCON" build \
  --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" "${launcher[@]}" >"$WS/build.log" 2>&1 \
  || { tail -60 "$WS/build.log" >&2; exit 1; }
log "built in ${SECONDS} s"

log "colcon test: $TESTS"
SECONDS=0
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 180 + RANDOM % 40 ))}"
"$COLCON" test --ctest-args -R "$TESTS" \
  >"$WS/test.log" 2>&1 || { tail -60 "$WS/test.log" >&2; exit 1; }
"$COLCON" test-result --verbose --test-result-base build/diseil_ros
ran="$(find build/diseil_ros/test_results -name '*.xml' | wc -l)"
[[ "$ran" -gt 0 ]] || { log "colcon test ran no test"; exit 1; }
log "tested in ${SECONDS} s"

# shellcheck disable=SC1091
set +u; source install/setup.sh; set -u
where="$(python -c 'import diseil_ros.graph.coordinator as c; print(c.__file__)')"
[[ "$where" == "$WS/install/"* ]] || { log "the sources came from $where, not the install"; exit 1; }
log "the installed coordinator, budget 2 ($where)"
SECONDS=0
install/diseil_ros/lib/diseil_ros/coordinator --ros-args -p budget:=2 -p out:="$WS/run"
python - "$WS/run/summary.json" <<'EOF'
import json, sys
summary = json.load(open(sys.argv[1]))
assert summary["demonstrations_used"] == 2, summary["demonstrations_used"]
print(f"[colcon] installed run: SR {summary['initial_success_rate']:.3f} -> "
      f"{summary['final_success_rate']:.3f}", file=sys.stderr)
EOF
log "ran in ${SECONDS} s; ok: $WS"
