#!/bin/bash
# Entry point of the wingswarm image: `entrypoint.sh world` or `entrypoint.sh agent` runs
# wingswarm-world or one wingswarm-agent in real time on the swarm clock, writing into the run
# folder (mounted from the host at the same path). First it applies the scenario's network loss
# (network.loss_*) for its host with nftables in the container's own network namespace (needs
# NET_ADMIN): `wingswarm netloss` prints the rules, or nothing when every loss is 0.
# The process runs as a child so that SIGTERM (docker stop) reaches it and it flushes its tables;
# at its end its exit status, CPU time and time from SIGTERM to exit go to a small YAML file that
# scripts/docker_swarm.sh gathers into the run folder's processes.yaml, and the loss rules with
# their counters to loss_counters.nft (gathered into network.yaml).
# Environment (docker/compose.yml sets it):
#   WINGSWARM_RUN              run folder
#   WINGSWARM_CONFIG           scenario file
#   WINGSWARM_EPOCH            swarm time = system clock - epoch [s, integer Unix time]
#   WINGSWARM_PROFILE          DDS participant profile (wingswarm.udp: UDPv4 only)
#   WINGSWARM_WORLD_ADDRESS    the world's IPv4 address (loss rules)
#   WINGSWARM_AGENT_ADDRESSES  every agent's IPv4 address in id order, comma-separated
#   WINGSWARM_ID               agent: plane id, 1..planes
#   WINGSWARM_SECURE           DDS Security folder (mounted read-only); empty: security off
set -euo pipefail

role=${1:-}
for v in WINGSWARM_RUN WINGSWARM_CONFIG WINGSWARM_EPOCH WINGSWARM_PROFILE \
         WINGSWARM_WORLD_ADDRESS WINGSWARM_AGENT_ADDRESSES; do
  if [ -z "${!v:-}" ]; then echo "entrypoint: $v is not set" >&2; exit 2; fi
done
common=(--config "$WINGSWARM_CONFIG" --profile "$WINGSWARM_PROFILE" --clock real
        --epoch "$WINGSWARM_EPOCH")
if [ -n "${WINGSWARM_SECURE:-}" ]; then common+=(--secure "$WINGSWARM_SECURE"); fi
case $role in
  world)
    host=0  # netloss: the world's host
    dir=$WINGSWARM_RUN
    log=$dir/world.log
    record=$dir/world_process.yaml
    cmd=(wingswarm-world "${common[@]}" --out "$dir")
    ;;
  agent)
    if [ -z "${WINGSWARM_ID:-}" ]; then echo "entrypoint: WINGSWARM_ID is not set" >&2; exit 2; fi
    host=$WINGSWARM_ID
    dir=$WINGSWARM_RUN/agents/$WINGSWARM_ID
    log=$dir/agent.log
    record=$dir/process.yaml
    cmd=(wingswarm-agent --id "$WINGSWARM_ID" "${common[@]}" --out "$dir")
    ;;
  *)
    echo "usage: entrypoint.sh world|agent (not '$role')" >&2
    exit 2
    ;;
esac
mkdir -p "$dir"
exec >>"$log" 2>&1

wingswarm netloss --config "$WINGSWARM_CONFIG" --agent "$host" \
  --world-address "$WINGSWARM_WORLD_ADDRESS" --agent-addresses "$WINGSWARM_AGENT_ADDRESSES" \
  >/tmp/loss.nft
if [ -s /tmp/loss.nft ]; then
  nft -f /tmp/loss.nft
  cp /tmp/loss.nft "$dir/loss.nft"
  echo "entrypoint: network loss rules applied ($dir/loss.nft)"
fi

"${cmd[@]}" &
child=$!
stopped_at=
trap 'stopped_at=$(date +%s.%N); kill -TERM "$child" 2>/dev/null || true' TERM INT
# A trapped signal ends `wait` early; wait again until the child is gone, then take its status.
wait "$child" || true
while kill -0 "$child" 2>/dev/null; do wait "$child" || true; done
rc=0
wait "$child" || rc=$?
# `times` in this shell (in a pipe it would run in a subshell, which has no children): its second
# line is the children's user and system time, "XmY.YYYs XmY.YYYs" (the process, and the few
# milliseconds of netloss and nft before it).
times >/tmp/times
ended_at=$(date +%s.%N)
if [ -s /tmp/loss.nft ]; then  # the rules' counters, for the run folder's network.yaml
  awk '/^table / { print $2, $3 }' /tmp/loss.nft | while read -r family table; do
    nft list table "$family" "$table"
  done >"$dir/loss_counters.nft" || true
fi
cpu=$(awk 'NR == 2 { s = 0
  for (i = 1; i <= 2; i++) { split($i, ms, "m"); s += ms[1] * 60 + ms[2] }
  printf "%.3f", s }' /tmp/times)
stop_seconds=$(awk -v a="$stopped_at" -v b="$ended_at" \
  'BEGIN { printf "%.3f", a == "" ? -1 : b - a }')
echo "{exit: $rc, cpu: $cpu, stop_seconds: $stop_seconds}" >"$record"
exit "$rc"
