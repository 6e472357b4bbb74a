#!/usr/bin/env bash
# The main job: set up (Debian packages), build, and fly the most complete simulated flight that
# exists (the paper's 3-plane alternating box with receding-horizon NMPC), printing its summary and
# writing its run folder under runs/, then write its report (the paper's figures and tables) into
# the run folder. Extra arguments go to wingswarm-sim and override these.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh release wingswarm-sim wingswarm
out=${WINGSWARM_RUN_DIR:-runs/$(date -u +%Y%m%dT%H%M%SZ)-box3}
./build/release/sim_world/wingswarm-sim --scenario box --planes 3 --duration 60 --seed 1 \
  --loss 0.1 --out "$out" "$@"
./build/release/analysis/wingswarm report "$out" --out "$out/report"
echo "report: $out/report/report.html (Markdown: $out/report/report.md)"
