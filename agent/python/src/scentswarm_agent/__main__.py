"""``python -m scentswarm_agent --run NAME --id N --controller exact|fuzzy``."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading

from .agent import DEFAULT_ENDPOINT, Options, run
from .controllers import BUILT_IN


# Set by a launcher of ours (`scentswarm bench`, ...) that gave this process
# its lifeline as standard input: the read end of a pipe whose write end the
# launcher holds and never writes to (scentswarm_net::lifeline, in Rust).
LIFELINE_ENV = "SCENTSWARM_LIFELINE"


def _watch_lifeline(stop: threading.Event) -> None:
    """Waits for standard input's end: the launcher is gone then, and the agent stops as on Ctrl-C. The pipe
    is shared with the launcher's other children, and a Rust one makes it non-blocking: wait until it is
    readable, then read (end-of-file, or bytes to drop: a launcher of ours writes none)."""
    import select

    fd = sys.stdin.fileno()
    try:
        while True:
            select.select([fd], [], [])
            try:
                if not os.read(fd, 256):
                    break
            except BlockingIOError:
                continue
    except OSError:
        pass
    logging.getLogger("scentswarm_agent").warning("the launcher that started this agent is gone: stopping")
    stop.set()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m scentswarm_agent", description="Drive one vehicle of a scentswarm run.")
    p.add_argument("--run", default="demo", help="the run (default demo)")
    p.add_argument("--id", type=int, required=True, help="the vehicle's id")
    p.add_argument("--controller", choices=sorted(BUILT_IN), required=True)
    p.add_argument("--connect", default=DEFAULT_ENDPOINT, help=f"the router (default {DEFAULT_ENDPOINT})")
    p.add_argument("--zenoh-config", help="a Zenoh client configuration (a secure run's agent-N.json5)")
    p.add_argument("--connect-timeout-s", type=float, default=60.0,
                   help="how long to wait for the router, s (default 60)")
    a = p.parse_args(argv)
    if not 0 <= a.id < 2**32:
        p.error(f"--id {a.id}: a vehicle id is 0 to 4294967295")
    if not 0 < a.connect_timeout_s <= 86_400:
        p.error(f"--connect-timeout-s {a.connect_timeout_s:g}: give more than 0 and at most 86400 seconds")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: stop.set())
    if os.environ.get(LIFELINE_ENV) == "stdin":
        threading.Thread(target=_watch_lifeline, args=(stop,), name="lifeline", daemon=True).start()
    try:
        run(a.controller, Options(a.run, a.id, a.connect, a.zenoh_config, connect_timeout_s=a.connect_timeout_s), stop)
    except Exception as e:  # noqa: BLE001 - one sentence, not a traceback
        print(f"scentswarm-agent: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
