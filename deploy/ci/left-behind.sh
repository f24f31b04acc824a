#!/usr/bin/env bash
# Nothing left behind: lists every process still running from this
# checkout's binaries (target/*: scentswarm, world, agent, bench-agent, test
# binaries), any chip simulator (scentswarm-simavr, built into run
# directories), any Python agent (python -m scentswarm_agent) and any Docker
# engine of deploy/swarm/engines.sh, and exits 1
# if there is one. .ci/run calls it last; run it yourself after a run or a
# test: `bash deploy/ci/left-behind.sh`. Processes are read from /proc by
# their executable's path; zombies (ended, waiting to be reaped) are not
# counted.
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
left=0
for d in /proc/[0-9]*; do
  pid=${d#/proc/}
  [ "$pid" = "$$" ] && continue
  exe=$(readlink "$d/exe" 2>/dev/null) || continue
  cmd=$(tr '\0' ' ' <"$d/cmdline" 2>/dev/null) || continue
  case "$exe" in
    # A Docker engine of deploy/swarm/engines.sh (its data root is in a
    # state directory named *engines*), not the machine's own.
    */dockerd) case "$cmd" in *--data-root*engines*) ;; *) continue ;; esac ;;
    "$root"/target/*|*/scentswarm-simavr|*/scentswarm-simavr" (deleted)") ;;
    *) case "$cmd" in *"-m scentswarm_agent"*) ;; *) continue ;; esac ;;
  esac
  # The state is the field after the command's closing parenthesis.
  stat=$(cat "$d/stat" 2>/dev/null) || continue
  state=${stat##*) }
  state=${state%% *}
  [ "$state" = Z ] && continue
  if ((left == 0)); then
    echo "processes left behind (pid, parent, command):" >&2
  fi
  printf '  %s %s %s\n' "$pid" "$(cut -d' ' -f2 <<<"${stat##*) }")" "${cmd:0:200}" >&2
  left=$((left + 1))
done
if ((left > 0)); then
  echo "$left processes of this checkout's binaries are still running: a test or a run left them (each should end with its launcher)" >&2
  exit 1
fi
echo "no process of this checkout's binaries is left running"
