#!/usr/bin/env bash
# The main job: set up (Debian packages), build, and fly the most complete simulated flight that
# exists: the paper's 3-plane alternating box with receding-horizon NMPC as separate processes in
# real time (wingswarm-world and one wingswarm-agent per plane, each its own DDS participant),
# printing its summary, writing its run folder under runs/ and the report (the paper's figures
# and tables) into it. Extra arguments go to `wingswarm fly` and override these (e.g. --set
# world.gust_sigma=0.3, --clock lockstep).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh release wingswarm wingswarm-agent wingswarm-world
out=${WINGSWARM_RUN_DIR:-runs/$(date -u +%Y%m%dT%H%M%SZ)-box3}
./build/release/analysis/wingswarm fly --scenario box --planes 3 --duration 60 --seed 1 \
  --out "$out" "$@"
