#!/usr/bin/env bash
# The whole test suite: set up, build, run every ctest label (unit, integration, network,
# scenario) in the release build, the unit tests again under address + undefined-behaviour
# sanitizers, and each fuzz target for a bounded time.
# WINGSWARM_TEST_LABELS overrides the release run's label regex (e.g. "unit").
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
jobs=${WINGSWARM_JOBS:-$(nproc)}

echo "== release build and tests"
bash scripts/build.sh release
ctest --test-dir build/release --output-on-failure -j "$jobs" \
  -L "^(${WINGSWARM_TEST_LABELS:-unit|integration|network|scenario})$"

echo "== sanitizer build (address, undefined) and unit tests"
bash scripts/build.sh asan
ctest --test-dir build/asan --output-on-failure -j "$jobs" -L "^unit$"

echo "== fuzz targets (clang, libFuzzer), bounded time each"
bash scripts/build.sh fuzz wingswarm_fuzzers
if ctest --test-dir build/fuzz -N -L fuzz | grep -q "Total Tests: [1-9]"; then
  ctest --test-dir build/fuzz --output-on-failure -j "$jobs" -L fuzz
else
  echo "no fuzz targets yet"
fi
