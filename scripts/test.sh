#!/usr/bin/env bash
# The whole test suite: set up, build, run every ctest label (unit, integration, network,
# scenario) in the release build, the unit tests again under address + undefined-behaviour
# sanitizers, the tests of attempts side by side (the simulator's, the planning agent's) under
# the thread sanitizer, and each fuzz target for a bounded time.
# Integration and network tests measure real time (stream rates, failsafe and tracking-loss
# deadlines), so they run one at a time, never beside the CPU-heavy scenario flights.
# WINGSWARM_TEST_LABELS overrides the labels of the release run (e.g. "unit").
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
jobs=${WINGSWARM_JOBS:-$(nproc)}
labels=${WINGSWARM_TEST_LABELS:-unit|integration|network|scenario}

run_label() {  # label, parallel jobs
  if [[ "|$labels|" == *"|$1|"* ]]; then
    echo "== release: $1 tests"
    ctest --test-dir build/release --output-on-failure --no-tests=ignore -j "$2" -L "^$1\$"
  fi
}

echo "== release build"
bash scripts/build.sh release
run_label unit "$jobs"
run_label integration 1
run_label network 1
run_label scenario "$jobs"

echo "== sanitizer build (address, undefined) and unit tests"
bash scripts/build.sh asan wingswarm_unit_tests
ctest --test-dir build/asan --output-on-failure -j "$jobs" -L "^unit$"

echo "== thread sanitizer build and the tests of attempts side by side (simulator, planning agent)"
bash scripts/build.sh tsan sim_world_swarm_simulator_test agent_planning_agent_test
ctest --test-dir build/tsan --output-on-failure -j "$jobs" \
  -R 'SwarmSimulator\.AttemptsBesideEachOther|PlanningAgent\.'

echo "== fuzz targets (clang, libFuzzer), bounded time each"
bash scripts/build.sh fuzz wingswarm_fuzzers
ctest --test-dir build/fuzz --output-on-failure --no-tests=ignore -j "$jobs" -L "^fuzz$"
