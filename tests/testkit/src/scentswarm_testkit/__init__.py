"""What scentswarm's Python test packages (``tests/browser``,
``tests/recordings``) share: where our binaries are, a free port, waiting for
a condition. Binaries come from ``$SCENTSWARM_BIN`` (default: ``target/release``
under ``$SCENTSWARM_REPO``, else the directory the tests run from)."""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path
from typing import Any, Callable

# The repository: $SCENTSWARM_REPO, else the directory the tests run from.
REPO = Path(os.environ.get("SCENTSWARM_REPO", Path.cwd()))
BIN = Path(os.environ.get("SCENTSWARM_BIN", REPO / "target" / "release"))


def binary(name: str) -> str:
    """The path of our binary ``name``; fails saying how to build it."""
    path = BIN / name
    if not path.is_file():
        raise RuntimeError(f"{path} is missing: build it with `cargo build --release --workspace`")
    return str(path)


def free_port() -> int:
    """A loopback port free now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(what: str, check: Callable[[], Any], timeout: float = 30.0, every: float = 0.1) -> Any:
    """Calls ``check`` until it returns something truthy; fails naming ``what``."""
    end = time.monotonic() + timeout
    last: Any = None
    while time.monotonic() < end:
        try:
            last = check()
        except Exception as e:  # noqa: BLE001 - reported below if it never succeeds
            last = e
        if last and not isinstance(last, Exception):
            return last
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what} (last: {last!r})")
