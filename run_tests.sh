#!/usr/bin/env bash
# Runs the test suite in the project environment (after `bash setup.sh`):
#   bash run_tests.sh                 all tests: src/*/test and tests/
#   bash run_tests.sh -k smoke        the same, with extra pytest options
#   bash run_tests.sh tests/test_x.py only the paths given (plus any options)
# Exits with pytest's exit code (5, no tests collected, is a failure).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"

# shellcheck disable=SC1091
source "$ROOT/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# The harness (tests/ros_harness.py) is loaded as a plugin for every test directory: it
# sets a per-session ROS_DOMAIN_ID before any test imports rclpy, and gives the fixtures.
export PYTHONPATH="$ROOT/tests${PYTHONPATH:+:$PYTHONPATH}"
# Models are derived afresh in every test run (one cache shared by the run's processes).
if [ -z "${ARM_MODEL_CACHE:-}" ]; then
  ARM_MODEL_CACHE="$(mktemp -d -t arm_model_cache.XXXXXX)"
  export ARM_MODEL_CACHE
  trap 'rm -rf "$ARM_MODEL_CACHE"' EXIT
fi
# Compiled NLPs (arm_optimizer.local_ipopt.compiled_nlp) likewise, one cache for the run.
if [ -z "${ARM_OPTIMIZER_CACHE:-}" ]; then
  ARM_OPTIMIZER_CACHE="$(mktemp -d -t arm_optimizer_cache.XXXXXX)"
  export ARM_OPTIMIZER_CACHE
  trap 'rm -rf "$ARM_MODEL_CACHE" "$ARM_OPTIMIZER_CACHE"' EXIT
fi

paths=()
for a in "$@"; do
  case "$a" in -*) ;; *) [ -e "${a%%::*}" ] && paths+=("$a") ;; esac
done
full_suite=0
[ "$#" -eq 0 ] && full_suite=1     # the whole suite, as CI runs it
if [ "${#paths[@]}" -eq 0 ]; then
  shopt -s nullglob
  paths=(src/*/test tests)
  shopt -u nullglob
  set -- "${paths[@]}" "$@"
fi

# arm26's derivation (under a minute; 7-13 minutes before the derivation walked the DAG) is
# shared by many tests, and arm26_wrapped's (about 6 minutes) is close to the per-test limit:
# the whole suite (no arguments) derives both once here, into the run's cache, and the tests
# load them from there
if [ "$full_suite" = 1 ]; then
  for m in arm26 arm26_wrapped; do
    echo "run_tests.sh: deriving $m into the run's model cache (once)"
    python -c "from arm_model.model import load_builtin; m = load_builtin('$m'); \
print(f'run_tests.sh: {m.name} derived in {m.derivation_time:.0f} s')"
  done
fi

set +e
# (lark, used by rosidl's Python, imports the deprecated sre_* modules: not ours to fix)
python -m pytest -q -p ros_harness --timeout="${PYTEST_TIMEOUT:-900}" \
  -W "ignore:module 'sre_parse' is deprecated:DeprecationWarning" \
  -W "ignore:module 'sre_constants' is deprecated:DeprecationWarning" \
  "$@"
rc=$?
set -e
exit "$rc"
