#!/usr/bin/env bash
# Looks at a live `scentswarm up` run with tools we did not write (curl against
# Zenoh's REST plugin, the Python client eclipse-zenoh, and zenoh-cli), using the
# exact commands the README shows, and checks the JSON they print.
#
# usage: deploy/ci/live-tools.sh VENV   (VENV has eclipse-zenoh==1.10.2 and zenoh-cli==0.7.0)
set -euo pipefail
venv=${1:?usage: live-tools.sh VENV}
py="$venv/bin/python"
zenoh_cli="$venv/bin/zenoh"
bin=target/release
work=$(mktemp -d)
up_pid=
cleanup() {
  if [ -n "$up_pid" ] && kill -0 "$up_pid" 2>/dev/null; then kill -INT "$up_pid"; wait "$up_pid" || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "live-tools: $*" >&2; exit 1; }
check() { "$py" -c "$1" || fail "$2"; }

# The README's "see it work" command, with its defaults: multi, fuzzy, realtime ×10,
# run 'demo', router on 127.0.0.1:7447, REST on 127.0.0.1:8000.
"$bin/scentswarm" up --out "$work/run" > "$work/up.out" 2> "$work/up.err" &
up_pid=$!
for _ in $(seq 1 200); do
  if curl -sf 'http://127.0.0.1:8000/swarm/demo/world/state' 2>/dev/null \
     | "$py" -c 'import json,sys; d=json.load(sys.stdin); sys.exit(0 if d and d[0]["value"]["agents_alive"]==10 and d[0]["value"]["tick"]>3 else 1)' 2>/dev/null; then
    break
  fi
  kill -0 "$up_pid" 2>/dev/null || { cat "$work/up.err" >&2; fail "scentswarm up exited early"; }
  sleep 0.2
done

echo "== curl: world state through the REST plugin"
curl -s 'http://127.0.0.1:8000/swarm/demo/world/state' > "$work/state.json"
check "
import json
d = json.load(open('$work/state.json'))
assert d[0]['key'] == 'swarm/demo/world/state', d[0]['key']
v = d[0]['value']
assert v['run'] == 'demo' and v['scenario'] == 'multi' and v['agents_alive'] == 10, v
assert len(v['vehicles']) == 10 and v['metrics']['collisions'] == 0
print('  tick', v['tick'], 'agents alive', v['agents_alive'])
" "REST world/state is not what it should be"

echo "== curl: everything of the run"
curl -s 'http://127.0.0.1:8000/swarm/demo/**' > "$work/all.json"
check "
import json
keys = sorted(r['key'] for r in json.load(open('$work/all.json')))
agents = [k for k in keys if k.startswith('swarm/demo/agent/')]
spawns = [k for k in keys if k.startswith('swarm/demo/world/spawn/')]
assert 'swarm/demo/world/state' in keys, keys
assert len(agents) == 10 and len(spawns) == 10, keys
print('  ', len(keys), 'replies')
" "REST swarm/demo/** is missing replies"

echo "== curl: the live view that up starts by default (http://127.0.0.1:8080/)"
head -n1 "$work/up.err" | grep -q '^view: http://127.0.0.1:8080/' || fail "up did not print the view's address first"
curl -sf 'http://127.0.0.1:8080/' | grep -q '<title>scentswarm view</title>' || fail "the view's page is not served"
# The address up printed carries the view's token; without it the API refuses.
view_url=$(head -n1 "$work/up.err" | grep -o 'http://127.0.0.1:8080/?token=[0-9a-f]*' | head -n1)
[ -n "$view_url" ] || fail "up's view address has no token"
token=${view_url#*token=}
curl -sf "http://127.0.0.1:8080/api/info?token=$token" > "$work/info.json"
check "
import json
d = json.load(open('$work/info.json'))
assert d == {'mode': 'live', 'run': 'demo', 'operator': True}, d
" "the view's /api/info is not what it should be"
code=$(curl -s -o /dev/null -w '%{http_code}' 'http://127.0.0.1:8080/api/info')
[ "$code" = 401 ] || fail "the view's /api/info answered $code without its token (401 expected)"

echo "== curl: a stream of poses (server-sent events)"
timeout 3 curl -s -N -H 'Accept: text/event-stream' 'http://127.0.0.1:8000/swarm/demo/world/pose/*' > "$work/sse.txt" || true
grep -q '"key":"swarm/demo/world/pose/' "$work/sse.txt" || fail "no pose arrived on the event stream"
echo "  $(grep -c '^data:' "$work/sse.txt") poses in 3 s"

echo "== Python client"
"$py" - > "$work/py.txt" <<'PY'
import json, zenoh
conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", '["tcp/127.0.0.1:7447"]')
with zenoh.open(conf) as session:
    for reply in session.get("swarm/demo/agent/*/state"):
        state = json.loads(reply.ok.payload.to_string())
        print(reply.ok.key_expr, state["controller"], state["counters"]["answered"])
PY
cat "$work/py.txt"
[ "$(grep -c '^swarm/demo/agent/[0-9]*/state fuzzy [1-9]' "$work/py.txt")" = 10 ] || fail "the Python client did not get 10 agent states"

echo "== zenoh-cli: get, liveliness, subscribe"
"$zenoh_cli" --mode client --connect tcp/127.0.0.1:7447 get --decoder text -s 'swarm/demo/world/state' > "$work/cli-state.txt"
check "
import json
v = json.loads(open('$work/cli-state.txt').read().strip().splitlines()[0])
assert v['run'] == 'demo' and v['agents_alive'] == 10, v
" "zenoh-cli get world/state"
timeout 5 "$zenoh_cli" --mode client --connect tcp/127.0.0.1:7447 liveliness get -k 'swarm/demo/alive/**' > "$work/cli-alive.txt" || true
[ "$(grep -c '"status": "ALIVE"' "$work/cli-alive.txt")" = 10 ] || { cat "$work/cli-alive.txt"; fail "zenoh-cli liveliness did not list 10 agents"; }
timeout 3 "$zenoh_cli" --mode client --connect tcp/127.0.0.1:7447 subscribe --decoder text -k 'swarm/demo/world/pose/*' > "$work/cli-poses.txt" || true
check "
import json
lines = [l for l in open('$work/cli-poses.txt') if l.startswith('{')]
assert lines, 'no pose'
p = json.loads(lines[0]); assert {'id','tick','x_p','y_p'} <= p.keys(), p
print('  ', len(lines), 'poses')
" "zenoh-cli subscribe to poses"

timeout 3 "$zenoh_cli" --mode client --connect tcp/127.0.0.1:7447 subscribe --decoder text -k 'swarm/demo/world/frame' > "$work/cli-frames.txt" || true
check "
import json
frames = [json.loads(l) for l in open('$work/cli-frames.txt') if l.startswith('{')]
assert frames, 'no frame'
f = frames[-1]
assert len(f['vehicles']) == 10, f
assert {v['status'] for v in f['vehicles']} <= {'running', 'stale', 'gone', 'cut'}, f
assert all(v['neighbour'] is None or 0 <= v['neighbour'] < 10 for v in f['vehicles']), f
print('  ', len(frames), 'frames of', len(f['vehicles']), 'vehicles')
" "zenoh-cli subscribe to world/frame"

echo "== scentswarm status"
"$bin/scentswarm" status --run demo | head -4

echo "== the run completes"
if wait "$up_pid"; then status=0; else status=$?; fi
up_pid=
[ "$status" = 0 ] || { cat "$work/up.err" >&2; fail "scentswarm up exited $status"; }
grep -q 'collisions' "$work/up.out" || fail "no summary printed"
test -s "$work/run/metrics.json" && test -s "$work/run/paths.png" || fail "run directory incomplete"
echo "live tools: all checks passed"
