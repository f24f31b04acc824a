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


def up_with_agent(out: Path, up_flags: list[str], vehicle: int, agent: list[str], timeout: float = 300.0) -> Path:
    """Runs ``scentswarm up --clock lockstep UP_FLAGS --external VEHICLE --out OUT`` with ``agent`` (a
    command; it is given ``--run``, ``--id`` and ``--connect``) driving that vehicle, and waits for the run
    to end; returns ``out``. The logs go beside it (``up.log``, ``agent.log``); whatever still runs at the
    end is stopped as Ctrl-C does."""
    import signal
    import subprocess

    port = free_port()
    run = f"ext{port}"
    logs = out.parent
    up = subprocess.Popen(
        [binary("scentswarm"), "up", *up_flags, "--clock", "lockstep", "--external", str(vehicle), "--run", run,
         "--port", str(port), "--rest", "none", "--view", "none", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=open(logs / "up.log", "w"))
    driver = subprocess.Popen(
        [*agent, "--run", run, "--id", str(vehicle), "--connect", f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.DEVNULL, stderr=open(logs / "agent.log", "w"))
    try:
        assert up.wait(timeout) == 0, (logs / "up.log").read_text()
    finally:
        for p in (up, driver):
            if p.poll() is None:
                os.kill(p.pid, signal.SIGINT)
                try:
                    p.wait(20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
    return out
