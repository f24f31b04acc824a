#!/usr/bin/env bash
# A swarm across Linux network namespaces, with real packet faults from nftables.
#
# The router and the world live in namespace ss-core; agent i lives in ss-a<i>,
# joined to ss-core by a veth pair: ss-c<i> (core side, 10.77.<i>.1/30) and
# ss-a<i> (agent side, 10.77.<i>.2/30). No other address is used. Several
# swarms can stand side by side: SS_NETNS_PREFIX (default ss-, at most 6
# characters) names the namespaces and devices, SS_NETNS_NET (default 77) is
# the second byte of their addresses. Faults are
# nftables rules in a netdev table on the core-side veth devices (ingress and
# egress hooks), as ZENOH-NOTES says: never in an inet output hook.
#
#   swarm-netns.sh up N                   create ss-core and N agent namespaces
#   swarm-netns.sh world TRANSPORT DIR ARGS...   run the world in ss-core (foreground),
#                                          listening on TRANSPORT (tcp or udp) port 7447
#   swarm-netns.sh agents TRANSPORT RUN N  start N agents in their namespaces (background;
#                                          PIDs in $STATE/agents.pid)
#   swarm-netns.sh drop PCT [IDS...]       drop PCT% of packets both ways on these agents' links (all by default)
#   swarm-netns.sh cut IDS...              drop every packet on these agents' links
#   swarm-netns.sh heal [IDS...]           remove the faults (of these agents, or all)
#   swarm-netns.sh down                    stop our agents, remove the rules and every namespace
#
# Zenoh is tuned so a cut is seen in about 3 s and heals in about 1.5 s: lease
# 3000 ms on both sides, and on the agents an open timeout of 1000 ms and a
# reconnect retry from 500 ms to 1 s. Needs root, iproute2 and nftables.
set -euo pipefail

STATE=${SS_NETNS_STATE:-/tmp/scentswarm-netns}
P=${SS_NETNS_PREFIX:-ss-}
NET=${SS_NETNS_NET:-77}
BIN=${SS_BIN:-$(cd "$(dirname "$0")/../.." && pwd)/target/release}
mkdir -p "$STATE"

die() { echo "swarm-netns: $*" >&2; exit 1; }
[[ $P =~ ^[a-z][a-z0-9-]{0,5}$ ]] || die "SS_NETNS_PREFIX must be 1 to 6 of a-z, 0-9 and -, starting with a letter; got '$P'"
[[ $NET =~ ^[0-9]+$ ]] && [ "$NET" -ge 1 ] && [ "$NET" -le 254 ] || die "SS_NETNS_NET must be 1 to 254, got '$NET'"
count() { cat "$STATE/count" 2>/dev/null || die "no swarm: run '$0 up N' first"; }
ids_or_all() { if [ $# -gt 0 ]; then echo "$@"; else seq 0 $(($(count) - 1)); fi; }
transport_ok() { [ "$1" = tcp ] || [ "$1" = udp ] || die "transport must be tcp or udp, got '$1'"; }

configs() {
  # Router (world) and client (agent) Zenoh configurations with the short lease.
  cat >"$STATE/router.json5" <<'EOF'
{ mode: "router", scouting: { multicast: { enabled: false } },
  transport: { link: { tx: { lease: 3000 } } } }
EOF
  cat >"$STATE/agent.json5" <<'EOF'
{ mode: "client", scouting: { multicast: { enabled: false } },
  connect: { retry: { period_init_ms: 500, period_max_ms: 1000, period_increase_factor: 2 } },
  transport: { link: { tx: { lease: 3000 } }, unicast: { open_timeout: 1000 } } }
EOF
}

up() {
  local n=${1:?usage: up N}
  [ "$n" -ge 1 ] && [ "$n" -le 250 ] || die "N must be 1 to 250"
  down_quiet
  ip netns add "${P}core"
  ip -n "${P}core" link set lo up
  for i in $(seq 0 $((n - 1))); do
    ip netns add "${P}a$i"
    ip -n "${P}a$i" link set lo up
    ip link add "${P}c$i" netns "${P}core" type veth peer name "${P}a$i" netns "${P}a$i"
    ip -n "${P}core" addr add "10.$NET.$i.1/30" dev "${P}c$i"
    ip -n "${P}a$i" addr add "10.$NET.$i.2/30" dev "${P}a$i"
    ip -n "${P}core" link set "${P}c$i" up
    ip -n "${P}a$i" link set "${P}a$i" up
  done
  ip netns exec "${P}core" nft add table netdev ssfault
  echo "$n" >"$STATE/count"
  configs
  echo "swarm-netns: ${P}core and $n agent namespaces are up"
}

world() {
  local transport=${1:?usage: world tcp|udp DIR ARGS...} dir=${2:?usage: world tcp|udp DIR ARGS...}
  transport_ok "$transport"
  shift 2
  exec ip netns exec "${P}core" "$BIN/world" --out "$dir" --listen "$transport/0.0.0.0:7447" \
    --zenoh-config "$STATE/router.json5" "$@"
}

agents() {
  local transport=${1:?usage: agents tcp|udp RUN N} run=${2:?usage: agents tcp|udp RUN N} n=${3:?usage: agents tcp|udp RUN N}
  transport_ok "$transport"
  : >"$STATE/agents.pid"
  for i in $(seq 0 $((n - 1))); do
    ZENOH_RUNTIME='(app:(worker_threads:1,max_blocking_threads:1),acc:(handover:app),tx:(handover:app),rx:(handover:app),net:(handover:app))' \
      ip netns exec "${P}a$i" "$BIN/agent" --run "$run" --id "$i" \
      --connect "$transport/10.$NET.$i.1:7447" --zenoh-config "$STATE/agent.json5" \
      >"$STATE/agent-$i.log" 2>&1 &
    echo $! >>"$STATE/agents.pid"
  done
}

rule() {
  # rule ID EXPR: the fault EXPR on both hooks of agent ID's core-side veth.
  local i=$1 expr=$2
  ip netns exec "${P}core" nft delete chain netdev ssfault "in$i" 2>/dev/null || true
  ip netns exec "${P}core" nft delete chain netdev ssfault "out$i" 2>/dev/null || true
  ip netns exec "${P}core" nft add chain netdev ssfault "in$i" "{ type filter hook ingress device \"${P}c$i\" priority 0; }"
  ip netns exec "${P}core" nft add chain netdev ssfault "out$i" "{ type filter hook egress device \"${P}c$i\" priority 0; }"
  ip netns exec "${P}core" nft add rule netdev ssfault "in$i" $expr
  ip netns exec "${P}core" nft add rule netdev ssfault "out$i" $expr
}

drop() {
  local pct=${1:?usage: drop PCT [IDS...]}
  shift
  [ "$pct" -ge 0 ] && [ "$pct" -le 100 ] || die "PCT must be 0 to 100"
  for i in $(ids_or_all "$@"); do rule "$i" "numgen random mod 100 < $pct drop"; done
}

cut() {
  [ $# -ge 1 ] || die "usage: cut IDS..."
  for i in "$@"; do rule "$i" "drop"; done
}

heal() {
  for i in $(ids_or_all "$@"); do
    ip netns exec "${P}core" nft delete chain netdev ssfault "in$i" 2>/dev/null || true
    ip netns exec "${P}core" nft delete chain netdev ssfault "out$i" 2>/dev/null || true
  done
}

down_quiet() {
  if [ -f "$STATE/agents.pid" ]; then
    while read -r pid; do kill "$pid" 2>/dev/null || true; done <"$STATE/agents.pid"
    rm -f "$STATE/agents.pid"
  fi
  ip netns exec "${P}core" nft delete table netdev ssfault 2>/dev/null || true
  for ns in $(ip netns list | awk '{print $1}' | grep -E "^${P}(core|a[0-9]+)\$" || true); do
    ip netns del "$ns"
  done
  rm -f "$STATE/count"
}

down() { down_quiet; echo "swarm-netns: down"; }

[ "$(id -u)" = 0 ] || die "needs root (network namespaces and nftables)"
command -v ip >/dev/null || die "needs iproute2 (apt-get install iproute2)"
command -v nft >/dev/null || die "needs nftables (apt-get install nftables)"
cmd=${1:-}
shift || true
case "$cmd" in
  up) up "$@" ;;
  world) world "$@" ;;
  agents) agents "$@" ;;
  drop) drop "$@" ;;
  cut) cut "$@" ;;
  heal) heal "$@" ;;
  down) down ;;
  *) sed -n '2,22p' "$0"; exit 2 ;;
esac
