"""Ctrl-C stops a long run from Python (KeyboardInterrupt), with the
built-in controllers (the GIL released) and with a Python controller."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

LONG = {
    "built-in": "ss.sim(ss.Scenario.builtin('random', agents=20000, duration=3600.0), threads=1)",
    "python": "ss.sim(ss.Scenario.builtin('random', agents=2000, duration=3600.0), controllers=lambda r: (lambda m: (0.1, 0.1)))",
}


def _default_sigint() -> None:
    # A process started in the background by a shell without job control
    # (`(.ci/run &)`) inherits SIGINT ignored, and Python installs no
    # KeyboardInterrupt handler for a signal ignored at its start: the child
    # gets SIGINT as a terminal would give it.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("case", LONG)
def test_ctrl_c_stops_a_run(case: str) -> None:
    code = f"import scentswarm as ss\nprint('started', flush=True)\n{LONG[case]}\nprint('finished')"
    p = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
    )
    try:
        assert p.stdout.readline().strip() == "started"
        time.sleep(1.5)
        assert p.poll() is None, "the run ended before it was interrupted"
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
        took = time.monotonic() - sent
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert "KeyboardInterrupt" in err and "finished" not in out, err
    assert took < 10, f"it took {took:.1f} s to stop"
