"""Processes for the checks: every one started here, ended by its PID.

Binaries come from ``$SCENTSWARM_BIN`` (see ``scentswarm_testkit``).
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

from scentswarm_testkit import binary, free_port, wait_for  # noqa: F401 - re-exported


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
