"""A Zenoh router we did not write, with zenohd's command line.

``zenohd -c FILE`` opens the upstream ``eclipse-zenoh`` library (Zenoh 1.10.2,
built by the Zenoh project) in router mode with the configuration in FILE,
and serves until SIGTERM or SIGINT; ``zenohd --version`` prints the library's
version. This is the same router code as zenohd's binary (zenohd is a thin
``main`` around the same ``zenoh::open``), without its plugins loader, which
scentswarm's external-router test does not use. It replaces a nine-minute
``cargo install zenohd`` in CI.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from importlib.metadata import version


def main(argv: list[str] | None = None) -> int:
    """zenohd's ``-c FILE``, ``-l ENDPOINT`` and ``--version``."""
    p = argparse.ArgumentParser(prog="zenohd", description=__doc__.splitlines()[0])
    p.add_argument("-c", "--config", help="a Zenoh configuration file (JSON5)")
    p.add_argument("-l", "--listen", action="append", default=[], help="an endpoint to listen on")
    p.add_argument("--version", action="store_true", help="print the Zenoh version and exit")
    args = p.parse_args(argv)
    import zenoh

    if args.version:
        print(f"zenohd (eclipse-zenoh {version('eclipse-zenoh')}, router mode)")
        return 0
    try:
        conf = zenoh.Config.from_file(args.config) if args.config else zenoh.Config()
        conf.insert_json5("mode", '"router"')
        if args.listen:
            conf.insert_json5("listen/endpoints", repr(args.listen).replace("'", '"'))
    except Exception as e:  # noqa: BLE001 - one sentence naming the input
        print(f"zenohd: bad configuration {args.config}: {e}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, lambda *_: stop.set())
    with zenoh.open(conf) as session:
        print(f"zenohd: router {session.zid()} up", flush=True)
        stop.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
