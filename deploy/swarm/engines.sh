#!/usr/bin/env bash
# Several Docker engines on one machine, joined as one Docker Swarm: the
# machines of a lab, for trying deploy/stack.yaml and for its tests.
#
# Engine i (1..K) is a dockerd of its own (Debian's docker.io) in network
# namespace ${P}n<i>, with its own data root, exec root, socket and cgroup
# parent under $STATE/n<i>. Each namespace has one veth link to the bridge of
# namespace ${P}hub, at 10.NET.0.(10+i)/24; the hub is 10.NET.0.1 and reaches
# this machine over one more veth pair (10.NET.255.1 here, .2 in the hub), so
# this machine reaches every node as a lab's other machine would: by its
# address. No other address is used, and nothing is changed outside the
# namespaces but that veth and its route. Engine 1 is the swarm's manager, the
# others join it as workers; the image is copied to each (docker save | load:
# no registry).
#
#   engines.sh up K IMAGE...   K engines (1-9), joined as one swarm, each holding IMAGE...
#   engines.sh docker I ARGS...  docker against engine I (e.g. engines.sh docker 1 node ls)
#   engines.sh addr I          engine I's address (its node is named ${P}n<I>)
#   engines.sh cut I           cut engine I's link (its veth in the hub down)
#   engines.sh heal I          link it again
#   engines.sh down            every container, engine, mount, cgroup and namespace removed
#
# SS_ENGINES_STATE (default /tmp/scentswarm-engines), SS_ENGINES_PREFIX
# (default sse-, at most 5 characters) and SS_ENGINES_NET (default 213) let
# several stand side by side. Needs root, iproute2 and dockerd.
set -euo pipefail

STATE=${SS_ENGINES_STATE:-/tmp/scentswarm-engines}
P=${SS_ENGINES_PREFIX:-sse-}
NET=${SS_ENGINES_NET:-213}

die() { echo "engines.sh: $*" >&2; exit 1; }
[[ $P =~ ^[a-z][a-z0-9-]{0,4}$ ]] || die "SS_ENGINES_PREFIX must be 1 to 5 of a-z, 0-9 and -, starting with a letter; got '$P'"
[[ $NET =~ ^[0-9]+$ ]] && [ "$NET" -ge 1 ] && [ "$NET" -le 254 ] || die "SS_ENGINES_NET must be 1 to 254, got '$NET'"
count() { cat "$STATE/count" 2>/dev/null || die "no engines: run '$0 up K IMAGE...' first"; }
node_ok() { [[ ${1:-} =~ ^[1-9]$ ]] && [ "$1" -le "$(count)" ] || die "engine '${1:-}' is not one of 1 to $(count)"; }
addr() { echo "10.$NET.0.$((10 + $1))"; }
sock() { echo "unix://$STATE/n$1/docker.sock"; }
dk() { local i=$1; shift; docker -H "$(sock "$i")" "$@"; }

# One engine: its namespace and link, its dockerd, until it answers.
engine_up() {
  local i=$1 ns=${P}n$1 d=$STATE/n$1
  ip netns add "$ns"
  ip -n "$ns" link set lo up
  ip link add "${P}h$i" type veth peer name eth0 netns "$ns"
  ip link set "${P}h$i" netns "${P}hub"
  ip -n "${P}hub" link set "${P}h$i" master "${P}br" up
  ip -n "$ns" addr add "$(addr "$i")/24" dev eth0
  ip -n "$ns" link set eth0 up
  ip -n "$ns" route add default via "10.$NET.0.1"
  mkdir -p "$d/data" "$d/exec"
  # Its own cgroup parent: at `down` every process of its containers is found there.
  # In the namespace's network, with a host name of its own (the swarm's
  # node ${P}n<i>) and mounts of its own: a sysfs of its network (as `ip
  # netns exec` mounts) with this machine's cgroups kept under it, which
  # `ip netns exec` would hide. Its layers and mounts end with it.
  mkdir -p "$d/cgroup"
  nsenter --net="/run/netns/$ns" unshare --uts --mount --propagation slave sh -c '
    mount --rbind /sys/fs/cgroup "$1" && mount -t sysfs sysfs /sys &&
    mount --rbind "$1" /sys/fs/cgroup && hostname "$0" && shift && exec "$@"' \
    "${P}n$i" "$d/cgroup" \
    dockerd --config-file "$STATE/daemon.json" \
    --data-root "$d/data" --exec-root "$d/exec" --pidfile "$d/dockerd.pid" \
    -H "$(sock "$i")" --cgroup-parent "${P}n$i" >"$d/dockerd.log" 2>&1 &
  echo $! >"$d/dockerd.pid.started"
  local until=$((SECONDS + 60))
  until dk "$i" info >/dev/null 2>&1; do
    ((SECONDS < until)) || die "engine $i did not answer within 60 s:$(echo; tail -5 "$d/dockerd.log")"
    sleep 0.5
  done
}

up() {
  local k=${1:?usage: up K IMAGE...}
  shift
  [[ $k =~ ^[1-9]$ ]] || die "K must be 1 to 9, got '$k'"
  (($#)) || die "give the images every engine holds (built here: nothing can be pulled)"
  command -v dockerd >/dev/null || die "dockerd is not installed (Debian's docker.io)"
  for img in "$@"; do docker image inspect "$img" >/dev/null 2>&1 || die "image $img is not on this machine's engine"; done
  ip route show | grep -q "10\.$NET\." && die "10.$NET.0.0/16 is in use on this machine: set SS_ENGINES_NET"
  down_quiet
  mkdir -p "$STATE"
  echo "$k" >"$STATE/count"
  # Containers log to files; no registry, no mirrors; the small images need no overlay.
  echo '{"storage-driver": "vfs", "log-driver": "json-file", "mtu": 1400}' >"$STATE/daemon.json"
  ip netns add "${P}hub"
  ip -n "${P}hub" link set lo up
  ip -n "${P}hub" link add "${P}br" type bridge
  ip -n "${P}hub" addr add "10.$NET.0.1/24" dev "${P}br"
  ip -n "${P}hub" link set "${P}br" up
  ip link add "${P}m" type veth peer name up0 netns "${P}hub"
  ip addr add "10.$NET.255.1/30" dev "${P}m"
  ip link set "${P}m" up
  ip -n "${P}hub" addr add "10.$NET.255.2/30" dev up0
  ip -n "${P}hub" link set up0 up
  ip netns exec "${P}hub" sysctl -qw net.ipv4.ip_forward=1
  ip route add "10.$NET.0.0/24" via "10.$NET.255.2"
  local i
  for i in $(seq 1 "$k"); do engine_up "$i"; done
  dk 1 swarm init --advertise-addr "$(addr 1)" --listen-addr "$(addr 1):2377" >/dev/null
  local token
  token=$(dk 1 swarm join-token -q worker)
  for i in $(seq 2 "$k"); do
    dk "$i" swarm join --token "$token" --advertise-addr "$(addr "$i")" --listen-addr "$(addr "$i"):2377" "$(addr 1):2377" >/dev/null
  done
  for i in $(seq 1 "$k"); do
    docker save "$@" | dk "$i" load -q >/dev/null
  done
  echo "engines.sh: $k engines in one swarm (manager $(addr 1)), each holding $*"
}

cut() { node_ok "$1"; ip -n "${P}hub" link set "${P}h$1" down; }
heal() { node_ok "$1"; ip -n "${P}hub" link set "${P}h$1" up; }

# Every process in a cgroup tree (v1 or v2) SIGKILLed, then the tree removed.
cgroup_gone() {
  local name=$1 root dir
  for root in /sys/fs/cgroup /sys/fs/cgroup/*; do
    dir=$root/$name
    [ -d "$dir" ] || continue
    find "$dir" -name cgroup.procs -exec cat {} + 2>/dev/null | xargs -r kill -KILL 2>/dev/null || true
    sleep 0.2
    find "$dir" -depth -type d -exec rmdir {} + 2>/dev/null || true
  done
}

down_quiet() {
  [ -f "$STATE/count" ] || { ip netns list | grep -qw "${P}hub" || return 0; }
  local k i ns pid
  k=$(cat "$STATE/count" 2>/dev/null || echo 9)
  for i in $(seq 1 "$k"); do
    ns=${P}n$i
    if [ -S "$STATE/n$i/docker.sock" ]; then
      timeout 20 docker -H "$(sock "$i")" swarm leave --force >/dev/null 2>&1 || true
      timeout 20 docker -H "$(sock "$i")" ps -aq 2>/dev/null | xargs -r timeout 30 docker -H "$(sock "$i")" rm -f >/dev/null 2>&1 || true
    fi
    pid=$(cat "$STATE/n$i/dockerd.pid.started" 2>/dev/null || true)
    if [ -n "$pid" ] && kill -TERM "$pid" 2>/dev/null; then
      for _ in $(seq 1 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
    fi
    # What is left of the engine (its containerd, shims, a dockerd that
    # would not stop) and of its containers.
    cgroup_gone "${P}n$i"
    ip netns pids "$ns" 2>/dev/null | xargs -r kill -KILL 2>/dev/null || true
  done
  # Its mounts (layers, netns files), deepest first, before the files go.
  if [ -d "$STATE" ]; then
    findmnt -rn -o TARGET | grep -F "$STATE/" | sort -r | xargs -r -n1 umount -l 2>/dev/null || true
  fi
  ip route del "10.$NET.0.0/24" 2>/dev/null || true
  ip link del "${P}m" 2>/dev/null || true
  for ns in $(ip netns list | awk '{print $1}' | grep -E "^${P}(hub|n[1-9])$" || true); do
    ip netns pids "$ns" 2>/dev/null | xargs -r kill -KILL 2>/dev/null || true
    ip netns del "$ns"
  done
  rm -rf "$STATE"
}

case ${1:-} in
  up) shift; up "$@" ;;
  docker) shift; node_ok "${1:-}"; i=$1; shift; dk "$i" "$@" ;;
  addr) node_ok "${2:-}"; addr "$2" ;;
  cut) cut "${2:-}" ;;
  heal) heal "${2:-}" ;;
  down) down_quiet ;;
  *) die "usage: $0 up K IMAGE... | docker I ARGS... | addr I | cut I | heal I | down" ;;
esac
