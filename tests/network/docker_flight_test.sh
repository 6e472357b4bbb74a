#!/usr/bin/env bash
# Network test (ctest label network): the swarm in Docker. scripts/docker_swarm.sh flies
# wingswarm-world and 3 agents, each in its own container, the 30 s box, once without loss and
# once with 20 % loss on the plans arriving at each agent (nftables in the containers).
#   GIVEN the build folder's executables, and a running dockerd or none (as in CI: then the script
#         starts its own and stops it)
#   WHEN  each flight is over
#   THEN  no collision; every agent received plans from each peer; with loss, the rules dropped
#         plan datagrams and no agent got all of its peers' plans; and no container or network
#         of the flight remains, nor a dockerd that the flight started.
# Prints each flight's stages and wall time. Run folders are removed when the test passes and kept
# (path printed) when it fails.
# Usage: tests/network/docker_flight_test.sh BUILD_DIR   (ctest passes its build folder)
set -euo pipefail

if [ $# -ne 1 ] || [ ! -d "$1" ]; then
  echo "usage: docker_flight_test.sh BUILD_DIR (a CMake build folder with the executables)" >&2
  exit 2
fi
build=$(realpath "$1")
repo=$(cd "$(dirname "$0")/../.." && pwd)
tool=$build/analysis/wingswarm
if ! "$tool" netloss --help >/dev/null 2>&1; then
  echo "docker_flight_test: $tool has no netloss command: loss cannot be applied" >&2
  exit 1
fi
if [ -x /usr/bin/docker ]; then docker_cli=/usr/bin/docker; else docker_cli=$(command -v docker); fi

failures=0
check() {  # description, then the command that must succeed
  local what=$1
  shift
  if "$@"; then echo "  ok: $what"; else echo "  FAILED: $what"; failures=$((failures + 1)); fi
}
field() { awk -v k="$1:" '$1 == k { print $2; exit }' "$2"; }  # a top-level YAML number
is() { awk -v a="$1" -v op="$2" -v b="$3" 'BEGIN {
  exit !(op == "==" ? a == b : op == ">" ? a > b : op == "<" ? a < b : 0) }'; }
none() { [ -z "$("$@")" ]; }  # a listing that must be empty
gone() { [[ $1 =~ ^[0-9]+$ ]] && [ "$1" -gt 1 ] && ! kill -0 "$1" 2>/dev/null; }  # a process

out=$(mktemp -d /tmp/wingswarm-docker-test.XXXXXX)
daemon_before=0
"$docker_cli" info >/dev/null 2>&1 && daemon_before=1
dockerds_before=$(pgrep -x dockerd | sort | tr '\n' ' ' || true)
containerds_before=$(pgrep -x containerd | sort | tr '\n' ' ' || true)
echo "docker_flight_test: dockerd processes before: ${dockerds_before:-none};" \
  "one answering: $([ $daemon_before -eq 1 ] && echo yes || echo no)"

fly() {  # name, extra options of docker_swarm.sh
  local name=$1 run=$out/$1
  shift
  echo "== $name: 3 planes, 30 s box, seed 1 $*"
  local t0=$SECONDS rc=0
  bash "$repo/scripts/docker_swarm.sh" --build-dir "$build" --scenario box --planes 3 \
    --duration 30 --seed 1 --out "$run" "$@" || rc=$?
  echo "== $name: docker_swarm.sh exit $rc after $((SECONDS - t0)) s"
  check "docker_swarm.sh exit 0" is "$rc" == 0
  check "summary.yaml written" test -f "$run/summary.yaml"
  if [ -f "$run/summary.yaml" ]; then
    check "collisions 0 (got $(field collisions "$run/summary.yaml"))" \
      is "$(field collisions "$run/summary.yaml")" == 0
    local share
    share=$(field least_plan_share "$run/summary.yaml")
    check "every agent received some of its peers' plans (least share $share)" is "$share" ">" 0
    if [ "$name" = loss ]; then
      check "no agent received all of its peers' plans under loss (least share $share)" \
        is "$share" "<" 1
    fi
  fi
  local i j received
  for i in 1 2 3; do
    for j in 1 2 3; do
      [ "$i" -ne "$j" ] || continue
      received=$(awk -v j="$j:" '/^peers:/ { p = 1; next } /^[^ ]/ { p = 0 }
        p && $1 == j { sub(/.*received: /, ""); sub(/,.*/, ""); print }' \
        "$run/agents/$i/summary.yaml" 2>/dev/null)
      check "agent $i received plans from agent $j (${received:-none})" is "${received:-0}" ">" 0
    done
  done
  if [ "$name" = loss ]; then
    local dropped
    dropped=$(grep -o 'plan_in_dropped: [0-9]*' "$run/network.yaml" 2>/dev/null |
              awk '{ s += $2 } END { print s + 0 }')
    check "the loss rules dropped plan datagrams ($dropped)" is "$dropped" ">" 0
  fi
  # Nothing of the flight remains.
  local project daemon_pid
  project=$(field project "$run/docker.yaml" 2>/dev/null || true)
  daemon_pid=$(field daemon_pid "$run/docker.yaml" 2>/dev/null || true)
  if [ "$daemon_before" -eq 1 ]; then
    check "no container of project ${project:-?} remains" \
      none "$docker_cli" ps -aq --filter "label=com.docker.compose.project=${project:-?}"
    check "no network of project ${project:-?} remains" \
      none "$docker_cli" network ls -q --filter "label=com.docker.compose.project=${project:-?}"
    check "the dockerd that ran before still runs" "$docker_cli" info -f '{{.ID}}'
  else
    check "the flight started a dockerd (pid ${daemon_pid:-?})" is "${daemon_pid:-0}" ">" 1
    check "the flight's dockerd (pid ${daemon_pid:-?}) is gone" gone "${daemon_pid:-0}"
    check "no dockerd answers" none "$docker_cli" info -f '{{.ID}}' 2>/dev/null
    check "no mount of the flight's dockerd remains" none grep ' /run/docker/' /proc/self/mounts
  fi
  check "no dockerd other than those before (before: ${dockerds_before:-none})" \
    test "$(pgrep -x dockerd | sort | tr '\n' ' ' || true)" = "$dockerds_before"
  check "no containerd other than those before (before: ${containerds_before:-none})" \
    test "$(pgrep -x containerd | sort | tr '\n' ' ' || true)" = "$containerds_before"
  if [ -f "$run/docker.yaml" ]; then sed -n '/^stage_seconds:/,$p' "$run/docker.yaml"; fi
}

fly none
fly loss --loss-plan 0.2

if [ "$failures" -eq 0 ]; then
  rm -rf "$out"
  echo "docker_flight_test: passed"
else
  echo "docker_flight_test: $failures check(s) failed; run folders kept in $out"
  exit 1
fi
