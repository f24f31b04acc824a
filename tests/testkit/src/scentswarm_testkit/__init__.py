"""What scentswarm's Python test packages (``tests/browser``,
``tests/recordings``, ``tests/ros2``, ``agent/python``, ``world/python``)
share: where our binaries are, a reserved port, waiting for a condition, the
records read strictly (tests/README.md lists them beside the Rust kit's). Binaries come from ``$SCENTSWARM_BIN`` (default: ``target/release``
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


# Ports this process holds: their lock files stay open (and locked) until it ends.
_HELD: dict[int, object] = {}


def _port_range() -> range:
    """The 10 000 ports below the kernel's ephemeral range (it never hands those out by itself), as
    scentswarm_net::ports picks them."""
    try:
        lo, hi = (int(x) for x in Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split())
    except (OSError, ValueError):
        lo, hi = 32768, 60999
    return range(lo - 10_000, lo) if lo >= 20_000 else range(max(hi + 1, 10_000), 65535)


def free_port() -> int:
    """A loopback port reserved for this process until it ends, without the bind-drop-reuse race: picked
    below the ephemeral range and locked with ``flock`` on ``$TMPDIR/scentswarm-ports/PORT.lock``, the same
    locks the Rust tests and benches take (scentswarm_net::ports), so no two processes of ours get one port."""
    import fcntl
    import tempfile

    locks = Path(tempfile.gettempdir()) / "scentswarm-ports"
    locks.mkdir(exist_ok=True)
    ports = _port_range()
    start = os.getpid() % len(ports)
    for i in range(len(ports)):
        port = ports[(start + i) % len(ports)]
        if port in _HELD:
            continue
        f = open(locks / f"{port}.lock", "a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        try:
            for kind in (socket.SOCK_STREAM, socket.SOCK_DGRAM):
                with socket.socket(socket.AF_INET, kind) as s:
                    s.bind(("127.0.0.1", port))
        except OSError:
            f.close()
            continue
        _HELD[port] = f
        return port
    raise RuntimeError(f"no loopback port free in {ports.start}..{ports.stop}")


def events(run_dir: Path) -> list[dict]:
    """``events.jsonl`` of a run directory, one dict a line. A missing file or a line that is not JSON is
    an error, so that a test expecting no such event cannot pass on an empty or broken log."""
    import json

    path = Path(run_dir) / "events.jsonl"
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as e:
            raise AssertionError(f"{path} line {n} is not JSON ({e}): {line!r}") from e
    return out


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
