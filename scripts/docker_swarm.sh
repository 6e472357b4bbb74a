#!/usr/bin/env bash
# The swarm in Docker: wingswarm-world and one wingswarm-agent per plane, each in its own container
# on one user network (UDPv4 only), in real time, as `wingswarm fly` flies them as processes.
# Stages, each timed:
#   daemon      use the running dockerd, or start one (vfs storage, no iptables, no default
#               bridge) and stop it at the end
#   base image  Debian with the executables' runtime packages (from ldd and dpkg -S), nftables
#               and iproute2: debian:<suite> plus apt where a registry answers, else made here by
#               mmdebstrap from Debian's archive and imported; cached, tagged by a hash of the
#               package list
#   image       docker/Dockerfile over the base: the build folder's executables, the source
#               tree's config/ and idl/qos/ at their own paths
#   flight      RUN/compose.yml (docker/compose.yml, or a copy with one agent per plane), the
#               containers made, the agents started, the world 4 s after them, its flight, the
#               agents stopped (SIGTERM: they flush their tables)
#   merge       `wingswarm merge RUN`: the agents' tables into the run folder, the summary
#   teardown    containers and network removed, dockerd stopped if this script started it
# The scenario file (RUN/config.yaml, by `wingswarm config`) is written and checked first. Loss
# (network.loss_*) is applied by nftables inside the containers (NET_ADMIN), from the rules
# `wingswarm netloss` prints for each host. Everything the script starts it removes, also on
# failure or Ctrl-C. The run folder is mounted into the containers at its own path, so the host
# has it afterwards (`wingswarm report RUN`); RUN/docker.yaml records the stages' times.
#
# Usage: scripts/docker_swarm.sh [options]
#   --planes N          number of planes (default 3)
#   --scenario NAME     box or search (default box)
#   --duration S        flight time [s] (default 60)
#   --seed K            seed of every random draw (default 1)
#   --config FILE       scenario file to start from (then only the options given override it)
#   --set KEY=VALUE     any setting of the scenario file (repeatable)
#   --loss-plan P       network.loss_plan: peers' plans dropped at each agent, 0..1
#   --loss-state P      network.loss_state: the world's state dropped at each agent, 0..1
#   --secure DIR        DDS Security with the PKI in DIR (scripts/swarm_pki.sh), mounted read-only
#                       into every container (never copied into the image or the run folder)
#   --out DIR           run folder, new or empty (default runs/<UTC stamp>-docker-<scenario><N>)
#   --build-dir DIR     take the executables from this CMake build folder as they are (default:
#                       run scripts/setup.sh and build build/release first, as scripts/main.sh does)
#   --keep-daemon       leave a dockerd this script started running (the next run starts faster;
#                       stop it with: kill $(cat /run/wingswarm-dockerd/dockerd.pid))
#   -h, --help          this text
# Needs root (dockerd, nftables) and the Debian packages docker.io, docker-compose, mmdebstrap.
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
me=docker_swarm

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
fail() { echo "$me: $*" >&2; exit 1; }
bad_usage() { echo "$me: $*" >&2; echo "$me: see --help" >&2; exit 2; }

scenario='' planes='' duration='' seed='' config_file='' out='' build_dir='' keep_daemon=0
secure=''
sets=()
while [ $# -gt 0 ]; do
  opt=$1
  case $opt in
    -h|--help) usage; exit 0 ;;
    --keep-daemon) keep_daemon=1; shift; continue ;;
    --planes|--scenario|--duration|--seed|--config|--set|--loss-plan|--loss-state|--out|\
    --build-dir|--secure)
      [ $# -ge 2 ] || bad_usage "$opt needs a value"
      val=$2; shift 2 ;;
    *) bad_usage "unknown option '$opt'" ;;
  esac
  case $opt in
    --planes)
      [[ $val =~ ^[0-9]+$ ]] && [ "$val" -ge 1 ] && [ "$val" -le 200 ] ||
        bad_usage "--planes wants an integer 1..200, not '$val'"
      planes=$val ;;
    --scenario)
      [[ $val == box || $val == search ]] || bad_usage "--scenario wants box or search, not '$val'"
      scenario=$val ;;
    --duration)
      [[ $val =~ ^[0-9]+([.][0-9]+)?$ ]] && awk -v d="$val" 'BEGIN { exit !(d > 0) }' ||
        bad_usage "--duration wants seconds > 0, not '$val'"
      duration=$val ;;
    --seed)
      [[ $val =~ ^[0-9]+$ ]] || bad_usage "--seed wants a non-negative integer, not '$val'"
      seed=$val ;;
    --config)
      [ -f "$val" ] || bad_usage "--config: no file '$val'"
      config_file=$(realpath "$val") ;;
    --set)
      [[ $val == ?*=* ]] || bad_usage "--set wants KEY=VALUE, not '$val'"
      sets+=("$val") ;;
    --loss-plan|--loss-state)
      [[ $val =~ ^([0-9]*[.])?[0-9]+$ ]] && awk -v p="$val" 'BEGIN { exit !(p <= 1) }' ||
        bad_usage "$opt wants a fraction 0..1, not '$val'"
      field=${opt#--}
      sets+=("network.${field/-/_}=$val") ;;
    --out) out=$val ;;
    --build-dir)
      [ -d "$val" ] || bad_usage "--build-dir: no folder '$val'"
      build_dir=$(realpath "$val") ;;
    --secure)
      [ -f "$val/ca.pem" ] && [ -f "$val/governance.p7s" ] ||
        bad_usage "--secure: '$val' holds no PKI (ca.pem, governance.p7s; scripts/swarm_pki.sh)"
      secure=$(realpath "$val") ;;
  esac
done
if [ -z "$config_file" ]; then  # the main job's flight unless told otherwise
  : "${scenario:=box}" "${planes:=3}" "${duration:=60}" "${seed:=1}"
fi
if [ -n "$out" ] && [ -e "$out" ]; then
  [ -d "$out" ] || fail "run folder $out exists and is not a folder"
  [ -z "$(ls -A "$out")" ] || fail "run folder $out exists and is not empty"
fi
[ "$(id -u)" -eq 0 ] || fail "needs root (dockerd, nftables in the containers)"

now() { date +%s.%N; }
script_started=$(now)
stage_names=() stage_seconds=()
stage_done() {  # name, start time, what happened
  local s
  s=$(awk -v a="$2" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }')
  stage_names+=("$1")
  stage_seconds+=("$s")
  echo "$me: $1: $3 ($s s)"
}

if [ -z "$build_dir" ]; then
  bash "$repo/scripts/setup.sh"
  bash "$repo/scripts/build.sh" release wingswarm wingswarm-agent wingswarm-world
  build_dir=$repo/build/release
fi
tool=$build_dir/analysis/wingswarm
executables=("$tool" "$build_dir/agent/wingswarm-agent" "$build_dir/sim_world/wingswarm-world")
for exe in "${executables[@]}"; do
  [ -x "$exe" ] || fail "no executable $exe (build it: scripts/build.sh release)"
done
# The source tree the executables were built from: their compiled-in paths point into it.
source_dir=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$build_dir/CMakeCache.txt" 2>/dev/null)
[ -d "$source_dir/config" ] && [ -f "$source_dir/idl/qos/wingswarm_profiles.xml" ] ||
  fail "$build_dir/CMakeCache.txt names no source tree with config/ and idl/qos/"

# The Debian client where both exist: /usr/local/bin/docker may be a newer one that shadows it.
if [ -x /usr/bin/docker ]; then docker_cli=/usr/bin/docker; else
  docker_cli=$(command -v docker) || fail "no docker client (Debian package docker.io)"
fi
docker() { command "$docker_cli" "$@"; }
command -v docker-compose >/dev/null || fail "no docker-compose (Debian package docker-compose)"
export DOCKER_BUILDKIT=0  # the classic builder: Debian's docker.io has no buildx

tmp=$(mktemp -d /tmp/wingswarm-docker.XXXXXX)
daemon_dir=/run/wingswarm-dockerd
daemon='' daemon_pid='' started_pid=-1 project='' run='' torn_down=0 teardown_failed=0

stop_daemon() {
  [ -n "$daemon_pid" ] || return 0
  if [ "$keep_daemon" -eq 1 ]; then
    echo "$me: dockerd (pid $daemon_pid) left running: kill \$(cat $daemon_dir/dockerd.pid)"
    return 0
  fi
  if [ -n "$(docker ps -q 2>/dev/null)" ]; then  # someone else's, started on it meanwhile
    echo "$me: dockerd (pid $daemon_pid) left running: it runs containers not of this flight" >&2
    teardown_failed=1
    return 0
  fi
  kill -TERM "$daemon_pid" 2>/dev/null || true
  for _ in $(seq 1 150); do kill -0 "$daemon_pid" 2>/dev/null || break; sleep 0.2; done
  if kill -0 "$daemon_pid" 2>/dev/null; then
    echo "$me: dockerd (pid $daemon_pid) did not stop in 30 s: killed" >&2
    kill -KILL "$daemon_pid" 2>/dev/null || true
  fi
  [ -z "$run" ] || cp "$daemon_dir/dockerd.log" "$run/dockerd.log" 2>/dev/null || true
  rm -rf "$daemon_dir"
  # dockerd leaves its bind mount of the host's network namespace behind.
  if mountpoint -q /run/docker/netns/default; then umount /run/docker/netns/default || true; fi
  daemon_pid=
}
compose() {
  docker-compose --ansi never --project-name "$project" --file "$run/compose.yml" "$@"
}
teardown() {
  [ "$torn_down" -eq 0 ] || return 0
  torn_down=1
  if [ -n "$project" ]; then
    if ! compose down --timeout 5 --remove-orphans >"$tmp/down.log" 2>&1; then
      echo "$me: docker-compose down failed:" >&2
      cat "$tmp/down.log" >&2
      teardown_failed=1
    fi
  fi
  stop_daemon
  rm -rf "$tmp"
}
on_exit() {
  local rc=$?
  trap - EXIT INT TERM
  teardown
  [ "$rc" -ne 0 ] || rc=$teardown_failed
  exit "$rc"
}
trap on_exit EXIT
trap 'echo "$me: interrupted" >&2; exit 130' INT
trap 'echo "$me: terminated" >&2; exit 143' TERM

# --- the scenario file, before anything costly ----------------------------------------------------
config_args=()
[ -z "$config_file" ] || config_args+=(--config "$config_file")
[ -z "$scenario" ] || config_args+=(--scenario "$scenario")
[ -z "$planes" ] || config_args+=(--planes "$planes")
[ -z "$duration" ] || config_args+=(--duration "$duration")
[ -z "$seed" ] || config_args+=(--seed "$seed")
for s in "${sets[@]}"; do config_args+=(--set "$s"); done
"$tool" config "${config_args[@]}" --out "$tmp/config.yaml" || fail "wingswarm config refused"
scenario_field() {  # a field of the scenario: section as written
  awk -v f="$1:" '/^scenario:/ { s = 1; next } /^[^ #]/ { s = 0 } s && $1 == f { print $2 }' \
    "$tmp/config.yaml"
}
planes=$(scenario_field planes)
flight_time=$(scenario_field duration)
[[ $planes =~ ^[0-9]+$ ]] && [ "$planes" -ge 1 ] && [ "$planes" -le 200 ] ||
  fail "scenario.planes must be 1..200 here (a /24 of addresses), not '$planes'"
[ -n "$out" ] || out=$repo/runs/$(date -u +%Y%m%dT%H%M%SZ)-docker-$(scenario_field name)$planes
for i in $(seq 1 "$planes"); do mkdir -p "$out/agents/$i"; done
run=$(realpath "$out")
# The processes read $tmp/config.yaml: the world rewrites its run folder's config.yaml as it
# starts, and a process reading that file then could find it half written.
cp "$tmp/config.yaml" "$run/config.yaml"

# --- daemon ---------------------------------------------------------------------------------------
t0=$(now)
if docker info >/dev/null 2>&1; then
  daemon=existing
  stage_done daemon "$t0" "using the running dockerd"
else
  [ -z "${DOCKER_HOST:-}" ] || fail "DOCKER_HOST=$DOCKER_HOST does not answer"
  command -v dockerd >/dev/null || fail "no dockerd (Debian package docker.io)"
  pidfile=$daemon_dir/dockerd.pid
  if [ -f "$pidfile" ] && kill -0 "$(cat "$pidfile")" 2>/dev/null; then
    fail "a dockerd (pid $(cat "$pidfile")) runs but does not answer"
  fi
  mkdir -p "$daemon_dir"
  # Its own session: Ctrl-C on this terminal must not stop it before the containers are removed.
  setsid dockerd --storage-driver=vfs --iptables=false --bridge=none --pidfile "$pidfile" \
    >"$daemon_dir/dockerd.log" 2>&1 </dev/null &
  daemon_pid=$!
  daemon=started
  for _ in $(seq 1 300); do
    docker info >/dev/null 2>&1 && break
    if ! kill -0 "$daemon_pid" 2>/dev/null; then
      tail -20 "$daemon_dir/dockerd.log" >&2
      daemon_pid=
      fail "dockerd ended as it started (its log above)"
    fi
    sleep 0.2
  done
  docker info >/dev/null 2>&1 || fail "dockerd (pid $daemon_pid) does not answer after 60 s"
  daemon_pid=$(cat "$pidfile")  # dockerd's own word (setsid has exec'd it: the same pid)
  started_pid=$daemon_pid
  stage_done daemon "$t0" "started dockerd (pid $daemon_pid, log $daemon_dir/dockerd.log)"
fi

# --- base image -----------------------------------------------------------------------------------
t0=$(now)
# The executables' shared libraries (ldd) and the Debian packages that hold them (dpkg -S), each
# library asked by its path as ldd prints it and as it resolves, with and without /usr (merged
# /usr: dpkg knows one spelling); one dpkg call for all of them.
: >"$tmp/libs"
for exe in "${executables[@]}"; do
  ldd "$exe" >"$tmp/ldd" 2>&1 || fail "ldd $exe: $(cat "$tmp/ldd")"
  ! grep -q 'not found' "$tmp/ldd" || fail "$exe lacks libraries: $(grep 'not found' "$tmp/ldd")"
  awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// && $2 ~ /^\(/ { print $1 }' "$tmp/ldd" \
    >>"$tmp/libs"
done
mapfile -t libs < <(sort -u "$tmp/libs")
spellings() {  # a library's paths as dpkg may know them
  local real
  real=$(realpath "$1")
  printf '%s\n' "$1" "$real" "/usr$1" "${1#/usr}" "/usr$real" "${real#/usr}"
}
declare -A owner=()
while read -r path pkg; do
  owner[$path]=${pkg%%:*}
done < <(for lib in "${libs[@]}"; do spellings "$lib"; done | sort -u |
           xargs dpkg -S 2>/dev/null | grep -v '^diversion' |
           sed -n 's/^\([^,:]*\).*: \(\/[^ ]*\)$/\2 \1/p')
packages=(nftables iproute2)
for lib in "${libs[@]}"; do
  pkg=
  for p in $(spellings "$lib"); do
    if [ -n "${owner[$p]:-}" ]; then pkg=${owner[$p]}; break; fi
  done
  [ -n "$pkg" ] || fail "no Debian package holds $lib (needed by the executables)"
  packages+=("$pkg")
done
mapfile -t packages < <(printf '%s\n' "${packages[@]}" | sort -u)
suite=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
[ -n "$suite" ] || fail "/etc/os-release names no Debian suite (VERSION_CODENAME)"
# mmdebstrap's options, and the recipe's files, count in the base's tag as its packages do.
mmdebstrap_options=(--variant=apt
  --dpkgopt='path-exclude=/usr/share/doc/*' --dpkgopt='path-exclude=/usr/share/man/*'
  --dpkgopt='path-exclude=/usr/share/locale/*' --dpkgopt='path-exclude=/usr/share/info/*')
base=wingswarm-base:$suite-$( { printf '%s\n' "$suite" "${packages[@]}" "${mmdebstrap_options[@]}"
                                cat "$repo/docker/base.Dockerfile"; } | sha256sum | cut -c1-12)
if docker image inspect "$base" >/dev/null 2>&1; then
  stage_done "base image" "$t0" "$base cached"
else
  if timeout 30 "$docker_cli" pull -q "debian:$suite" >"$tmp/pull.log" 2>&1; then
    mkdir "$tmp/base"
    docker build -q --network host -f "$repo/docker/base.Dockerfile" -t "$base" \
      --build-arg "DEBIAN_IMAGE=debian:$suite" --build-arg "PACKAGES=${packages[*]}" \
      "$tmp/base" >"$tmp/base.log" 2>&1 ||
      { cat "$tmp/base.log" >&2; fail "base image build failed (log above)"; }
    how="debian:$suite pulled, ${#packages[@]} packages installed"
  else
    echo "$me: no image registry ($(tail -1 "$tmp/pull.log"))"
    echo "$me: the base from Debian's archive instead (mmdebstrap, about a minute)"
    command -v mmdebstrap >/dev/null || fail "no mmdebstrap (Debian package mmdebstrap)"
    mmdebstrap "${mmdebstrap_options[@]}" --include="$(IFS=,; echo "${packages[*]}")" \
      "$suite" "$tmp/rootfs.tar" >"$tmp/mmdebstrap.log" 2>&1 ||
      { tail -30 "$tmp/mmdebstrap.log" >&2; fail "mmdebstrap failed (log above)"; }
    docker import -m "wingswarm base: $suite with ${packages[*]}" "$tmp/rootfs.tar" "$base" \
      >/dev/null
    rm -f "$tmp/rootfs.tar"
    how="made by mmdebstrap, ${#packages[@]} packages"
  fi
  # Older bases (another package list) are no longer used by this tree.
  for old in $(docker images wingswarm-base --format '{{.Repository}}:{{.Tag}}'); do
    [ "$old" = "$base" ] || docker rmi "$old" >/dev/null 2>&1 || true
  done
  stage_done "base image" "$t0" "$base $how"
fi

# --- image ----------------------------------------------------------------------------------------
t0=$(now)
image=wingswarm:local
ctx=$tmp/context
mkdir -p "$ctx/bin" "$ctx/src/idl"
cp "${executables[@]}" "$repo/docker/entrypoint.sh" "$ctx/bin/"
cp -r "$source_dir/config" "$ctx/src/config"
cp -r "$source_dir/idl/qos" "$ctx/src/idl/qos"
old_image=$(docker image inspect -f '{{.Id}}' "$image" 2>/dev/null || true)
docker build -q -f "$repo/docker/Dockerfile" -t "$image" --build-arg "BASE_IMAGE=$base" \
  --build-arg "SOURCE_DIR=$source_dir" "$ctx" >"$tmp/build.log" 2>&1 ||
  { cat "$tmp/build.log" >&2; fail "image build failed (log above)"; }
new_image=$(docker image inspect -f '{{.Id}}' "$image")
if [ -n "$old_image" ] && [ "$old_image" != "$new_image" ]; then
  docker rmi "$old_image" >/dev/null 2>&1 || true  # the previous build, unless still in use
fi
stage_done image "$t0" "$image (${new_image:7:12}) from $build_dir"

# --- flight ---------------------------------------------------------------------------------------
t0=$(now)
if [ "$planes" -eq 3 ]; then
  cp "$repo/docker/compose.yml" "$run/compose.yml"
else
  # agent1's lines once per plane, with its id and address; no other agent.
  awk -v n="$planes" '
    function agents(   i, k, l) {
      for (i = 1; i <= n; i++) {
        for (k = 1; k <= lines; k++) {
          l = block[k]
          sub(/agent1:/, "agent" i ":", l)
          sub(/WINGSWARM_ID: "1"/, "WINGSWARM_ID: \"" i "\"", l)
          sub(/\}\.11"/, "}." 10 + i "\"", l)
          print l
        }
      }
    }
    NR == 1 { print "# Written by scripts/docker_swarm.sh from docker/compose.yml, " n " plane(s)" }
    { sub(/\(here 3\)/, "(here " n ")") }
    /^  agent1:$/ { in1 = 1; block[++lines] = $0; next }
    /^  agent[0-9]+:$/ { if (in1) agents(); in1 = 0; skip = 1; next }
    /^    / && (in1 || skip) { if (in1) block[++lines] = $0; next }
    { if (in1) agents(); in1 = 0; skip = 0; print }' "$repo/docker/compose.yml" >"$run/compose.yml"
fi

# A /24 that no docker network and no route of this host uses yet.
mapfile -t networks < <(docker network ls -q)
used=$( { docker network inspect "${networks[@]}" \
            --format '{{range .IPAM.Config}}{{.Subnet}} {{end}}' 2>/dev/null || true
          ip -4 route; } | grep -o '[0-9]*\.[0-9]*\.[0-9]*\.' | sort -u)
net=
for k in $(seq 26 99); do
  if ! grep -qx "172\.29\.$k\." <<<"$used"; then net=172.29.$k; break; fi
done
[ -n "$net" ] || fail "no free /24 in 172.29.26-99.0 for the swarm's network"
addresses='' address_map="world: $net.10"  # the agents' (netloss), every host's (network.yaml)
for i in $(seq 1 "$planes"); do
  addresses+="${addresses:+,}$net.$((10 + i))"
  address_map+=", $i: $net.$((10 + i))"
done

project=wingswarm-$$
# Security off: an empty folder is mounted where the PKI would be (compose needs a source).
mkdir -p "$tmp/no-pki"
export WINGSWARM_IMAGE=$image WINGSWARM_RUN=$run WINGSWARM_CONFIG=$tmp/config.yaml \
  WINGSWARM_NET=$net WINGSWARM_AGENT_ADDRESSES=$addresses \
  WINGSWARM_PKI=${secure:-$tmp/no-pki} WINGSWARM_SECURE=${secure:+/wingswarm-pki}
WINGSWARM_EPOCH=$(date +%s)
export WINGSWARM_EPOCH
# Created first (with vfs each container copies the image: seconds), then all started at once.
# Containers start a second or so apart; the world flies only when every agent reports ready,
# which an agent does once it has matched every peer's participant both ways
# (AgentNode::discovered()).
compose up --no-start --no-build >"$tmp/up.log" 2>&1 ||
  { cat "$tmp/up.log" >&2; fail "docker-compose up failed (log above)"; }
created=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }')
ids=("$(compose ps -q world)")
for i in $(seq 1 "$planes"); do ids+=("$(compose ps -q "agent$i")"); done
t1=$(now)
starting=()
for id in "${ids[@]}"; do
  docker start "$id" >/dev/null &
  starting+=($!)
done
for pid in "${starting[@]}"; do wait "$pid" || fail "a container did not start"; done
started=$(awk -v a="$t1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }')
echo "$me: the world and $planes agent(s) on $net.0/24: created in $created s, started in" \
  "$started s (project $project, epoch $WINGSWARM_EPOCH)"

# The world waits up to its ready timeout (120 s) for the agents, then flies: if it still runs
# long after that and the flight, something hangs.
limit=$(awk -v d="$flight_time" 'BEGIN { printf "%d", d + 240 }')
tty=0
[ -t 1 ] && tty=1
shown='' printed=0 gone=()
while :; do
  # One docker call per second for all the containers: the flight is real time on few cores.
  mapfile -t state < <(docker inspect -f '{{.State.Running}}' "${ids[@]}")
  [ "${state[0]}" = true ] || break
  for i in $(seq 1 "$planes"); do
    if [ "${state[$i]}" != true ] && [ -z "${gone[$i]:-}" ]; then
      echo "$me: agent $i ended while the world flies (see $run/agents/$i/agent.log)" >&2
      gone[$i]=1
    fi
  done
  progress=$(grep -o 't = [0-9.]* of [0-9.]* s' "$run/world.log" 2>/dev/null | tail -1 || true)
  if [ -n "$progress" ] && [ "$progress" != "$shown" ]; then
    shown=$progress
    if [ "$tty" -eq 1 ]; then
      printf '\r%s: %s   ' "$me" "$progress"
    elif [ $((SECONDS - printed)) -ge 10 ]; then
      echo "$me: $progress"
      printed=$SECONDS
    fi
  fi
  if awk -v a="$t0" -v b="$(now)" -v l="$limit" 'BEGIN { exit !(b - a > l) }'; then
    echo "$me: the world still runs after $limit s: stopping it" >&2
    break
  fi
  sleep 1
done
[ "$tty" -eq 0 ] || echo
# The agents run until SIGTERM, then flush their tables (stop_grace_period in compose.yml).
compose stop >"$tmp/stop.log" 2>&1 ||
  { cat "$tmp/stop.log" >&2; fail "docker-compose stop failed (log above)"; }
mapfile -t exits < <(docker inspect -f '{{.State.ExitCode}}' "${ids[@]}")
# The entry points' records (exit status, CPU time, SIGTERM to exit) in one file, as fly's.
record() {  # name, record file, exit status docker saw
  if [ -f "$2" ]; then echo "$1: $(cat "$2")"; rm -f "$2"
  else echo "$1: {exit: $3, cpu: -1, stop_seconds: -1}"; fi
}
{
  record world "$run/world_process.yaml" "${exits[0]}"
  for i in $(seq 1 "$planes"); do
    record "agent_$i" "$run/agents/$i/process.yaml" "${exits[$i]}"
  done
} >"$run/processes.yaml"
# The hosts' addresses and loss counters in one file, as the network lab's (wingswarm fly --hosts
# netns): merge reports the plan datagrams dropped from it.
counters() {  # the counters of one host's rules as a YAML map, from its nft listing
  local f=$1/loss_counters.nft
  if [ -f "$f" ]; then
    sed -n 's/.*counter packets \([0-9]*\) bytes [0-9]*.*comment "\([^"]*\)".*/\2: \1/p' "$f" |
      paste -sd, | sed 's/,/, /g'
    rm -f "$f"
  fi
}
{
  echo "hosts: docker"
  echo "discovery: multicast"
  echo "profile: wingswarm.udp"
  echo "addresses: {$address_map}"
  echo "counters:"
  echo "  world: {$(counters "$run")}"
  for i in $(seq 1 "$planes"); do echo "  $i: {$(counters "$run/agents/$i")}"; done
} >"$run/network.yaml"
cpu=$(sed -n 's/.*cpu: \([-0-9.]*\).*/\1/p' "$run/processes.yaml" |
      awk '{ printf "%s%s", (NR == 1 ? "world " : (NR == 2 ? "; agents " : ", ")), $1 }')
stage_done flight "$t0" "exit codes: world ${exits[0]}, agents ${exits[*]:1}"

# --- merge ----------------------------------------------------------------------------------------
t0=$(now)
status=0
if [ -f "$run/world_summary.yaml" ]; then
  "$tool" merge "$run" || status=1
  echo "  CPU per container [s]: $cpu"
  merged="$run/summary.yaml"
else
  echo "$me: the world wrote no summary (exit ${exits[0]}): see $run/world.log" >&2
  tail -5 "$run/world.log" >&2 || true
  status=1
  merged="nothing to merge"
fi
for e in "${exits[@]}"; do [ "$e" -eq 0 ] || status=1; done
stage_done merge "$t0" "$merged"

# --- teardown -------------------------------------------------------------------------------------
t0=$(now)
teardown
[ "$teardown_failed" -eq 0 ] || status=1
what="containers and network removed"
if [ "$daemon" = started ]; then
  [ "$keep_daemon" -eq 1 ] && what+=", dockerd left running" || what+=", dockerd stopped"
fi
stage_done teardown "$t0" "$what"
total=$(awk -v a="$script_started" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }')

{
  echo "project: $project"
  echo "daemon: $daemon"
  echo "daemon_pid: $started_pid  # -1: a dockerd that ran before"
  echo "kept_daemon: $([ "$keep_daemon" -eq 1 ] && echo true || echo false)"
  echo "base_image: $base"
  echo "image: $image"
  echo "network: $net.0/24"
  echo "epoch: $WINGSWARM_EPOCH"
  echo "stage_seconds:"
  for k in "${!stage_names[@]}"; do echo "  ${stage_names[$k]// /_}: ${stage_seconds[$k]}"; done
  echo "  total: $total"
} >"$run/docker.yaml"
printf '%s: stages [s]:' "$me"
for k in "${!stage_names[@]}"; do printf ' %s %s;' "${stage_names[$k]}" "${stage_seconds[$k]}"; done
echo " total $total"
echo "$me: run folder $run"
exit "$status"
