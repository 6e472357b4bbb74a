#!/usr/bin/env bash
# The viewer's cost on this machine (docs/performance.md, "The viewer"): a 3-plane box flown in
# real time with `wingswarm fly --view`, once with one client reading the event stream all flight
# long (as a browser tab does) and once with none; the CPU seconds of the viewer and of each
# process from the flight's processes.yaml. Flights take /tmp/wingswarm-flight.lock, so that
# they do not share the machine with other flights.
# Usage: scripts/bench_viewer.sh [seconds per flight]
set -euo pipefail
cd "$(dirname "$0")/.."
duration=${1:-60}
bash scripts/build.sh release wingswarm wingswarm-agent wingswarm-world wingswarm-view >/dev/null
out=$(mktemp -d -t wingswarm-bench-view-XXXXXX)
trap 'rm -rf "$out"' EXIT
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
port=$((18700 + RANDOM % 1000))
for clients in 1 0; do
  run="$out/clients$clients"
  flock /tmp/wingswarm-flight.lock ./build/release/analysis/wingswarm fly --scenario box \
    --planes 3 --duration "$duration" --seed 1 --out "$run" --domain 93 --no-report \
    --no-progress --view "$port" >"$out/fly$clients.log" 2>&1 &
  fly=$!
  reader=
  if [ "$clients" -eq 1 ]; then
    # The stream's client: connects once the view answers, reads until the view ends.
    until curl -s -o /dev/null "http://127.0.0.1:$port/api/scene"; do
      kill -0 "$fly" 2>/dev/null || break
      sleep 0.2
    done
    curl -s -N "http://127.0.0.1:$port/api/stream" -o "$out/stream$clients.txt" &
    reader=$!
  fi
  wait "$fly"
  [ -z "$reader" ] || wait "$reader" || true
  events=0
  [ -f "$out/stream$clients.txt" ] && events=$(grep -c '^data: ' "$out/stream$clients.txt" || true)
  echo "clients $clients, events received $events, flight ${duration} s:"
  sed 's/^/  /' "$run/processes.yaml"
done
