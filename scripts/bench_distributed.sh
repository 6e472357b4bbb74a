#!/usr/bin/env bash
# The distributed flight's figures on this machine (docs/performance.md, "Distributed flights"):
# the box in real time with 3, 4 and 8 agent processes, each flight's summary as `wingswarm fly`
# prints it (intervals planned in time, solve times, plan latency, CPU per process).
# Usage: scripts/bench_distributed.sh [seconds per flight] [plane counts...]
set -euo pipefail
cd "$(dirname "$0")/.."
duration=${1:-60}
shift || true
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(3 4 8)
bash scripts/build.sh release wingswarm wingswarm-agent wingswarm-world >/dev/null
out=$(mktemp -d -t wingswarm-bench-XXXXXX)
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for n in "${counts[@]}"; do
  ./build/release/analysis/wingswarm fly --scenario box --planes "$n" --duration "$duration" \
    --seed 1 --out "$out/box$n" --domain $((60 + n)) --no-report --no-progress | grep -v '^run folder'
done
rm -rf "$out"
