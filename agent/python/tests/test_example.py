"""The example of a user's own controller drives vehicle 9 in a lockstep run."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
from pathlib import Path

from conftest import REPO, binary, free_port


def test_the_example_controller_drives_a_vehicle(tmp_path: Path) -> None:
    port, out = free_port(), tmp_path / "run"
    run = f"example{port}"
    up = subprocess.Popen(
        [binary("scentswarm"), "up", "--scenario", "multi", "--controller", "exact", "--duration", "150",
         "--clock", "lockstep", "--external", "9", "--run", run, "--port", str(port), "--rest", "none",
         "--view", "none", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=open(tmp_path / "up.log", "w"))
    agent = subprocess.Popen(
        [sys.executable, str(REPO / "agent" / "python" / "examples" / "bolder.py"), "--run", run, "--id", "9",
         "--connect", f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.DEVNULL, stderr=open(tmp_path / "agent.log", "w"))
    try:
        assert up.wait(300) == 0, (tmp_path / "up.log").read_text()
    finally:
        for p in (up, agent):
            if p.poll() is None:
                os.kill(p.pid, signal.SIGTERM)
                p.wait(10)
    with open(out / "trajectory.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["id"] == "9"]
    assert len(rows) == 151
    moved = ((float(rows[-1]["x_c"]) - float(rows[0]["x_c"])) ** 2 + (float(rows[-1]["y_c"]) - float(rows[0]["y_c"])) ** 2) ** 0.5
    assert moved > 5.0, f"vehicle 9 moved only {moved} m"
    assert '"stale_stop"' not in (out / "events.jsonl").read_text()
