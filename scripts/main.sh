#!/usr/bin/env bash
# The main job: set up (Debian packages), build, and fly the most complete simulated flight that
# exists, printing its summary and writing its run folder under runs/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh release wingswarm-sim
out=${WINGSWARM_RUN_DIR:-runs/$(date -u +%Y%m%dT%H%M%SZ)-trim-demo}
./build/release/sim_world/wingswarm-sim --scenario trim-demo --out "$out" "$@"
