"""Processes for the checks: every one started here, ended by its PID.

Binaries come from ``$SCENTSWARM_BIN`` (default: ``target/release`` under the
directory the tests run from).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from pathlib import Path
from typing import Any, Callable

REPO = Path(os.environ.get("SCENTSWARM_REPO", Path.cwd()))
BIN = Path(os.environ.get("SCENTSWARM_BIN", REPO / "target" / "release"))


def binary(name: str) -> str:
    path = BIN / name
    if not path.is_file():
        raise RuntimeError(f"{path} is missing: build it with `cargo build --release --workspace`")
    return str(path)


def free_port() -> int:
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


def run(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Runs a command of ours to its end."""
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout)


class Proc:
    """A long-running process of ours, its output in files under ``logs``."""

    def __init__(self, args: list[str], logs: Path, name: str):
        logs.mkdir(parents=True, exist_ok=True)
        self.out_path, self.err_path = logs / f"{name}.out", logs / f"{name}.err"
        self._out, self._err = open(self.out_path, "wb"), open(self.err_path, "wb")
        self.p = subprocess.Popen(args, stdout=self._out, stderr=self._err)

    def text(self) -> str:
        return self.out_path.read_text(errors="replace") + self.err_path.read_text(errors="replace")

    def stop(self, timeout: float = 20) -> int:
        """SIGINT (a clean stop), then SIGKILL if it does not end."""
        if self.p.poll() is None:
            os.kill(self.p.pid, signal.SIGINT)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                os.kill(self.p.pid, signal.SIGKILL)
                self.p.wait(5)
        self._out.close()
        self._err.close()
        return self.p.returncode
