"""One function, two ways: `bolder` (agent/python/examples/bolder.py) on
vehicle 4 in process gives the run a lockstep `scentswarm up --external 4`
gives with bolder.py driving vehicle 4 as an agent process over Zenoh."""

from __future__ import annotations

import csv
import importlib.util
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
from conftest import REPO, binary, free_port

import scentswarm as ss

EXAMPLE = REPO / "agent" / "python" / "examples" / "bolder.py"


def bolder():
    spec = importlib.util.spec_from_file_location("bolder_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.bolder


def lockstep(tmp_path: Path) -> Path:
    port, out = free_port(), tmp_path / "up"
    run = f"bolder{port}"
    up = subprocess.Popen(
        [binary("scentswarm"), "up", "--scenario", "multi", "--duration", "150", "--seed", "6",
         "--clock", "lockstep", "--external", "4", "--run", run, "--port", str(port), "--rest", "none",
         "--view", "none", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=open(tmp_path / "up.log", "w"))
    agent = subprocess.Popen(
        [sys.executable, str(EXAMPLE), "--run", run, "--id", "4", "--connect", f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.DEVNULL, stderr=open(tmp_path / "agent.log", "w"))
    try:
        assert up.wait(300) == 0, (tmp_path / "up.log").read_text()
    finally:
        for p in (up, agent):
            if p.poll() is None:
                os.kill(p.pid, signal.SIGINT)
                p.wait(20)
    return out


def test_bolder_in_process_is_bolder_behind_up_external(tmp_path: Path) -> None:
    out = lockstep(tmp_path)
    with open(out / "trajectory.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    run = ss.sim(ss.Scenario.builtin("multi", duration=150.0), seed=6, controllers={4: bolder()})
    tr = run.trajectory
    assert len(rows) == len(tr["t"])
    for name in ("x_c", "y_c", "theta", "u1", "u2"):
        theirs = np.array([float(r[name]) for r in rows])
        gap = np.abs(theirs - tr[name]).max()
        print(f"{name}: largest difference {gap:.1e}")
        assert gap < 1e-9, f"{name} differs by {gap}"
    ids = np.array([int(r["id"]) for r in rows])
    assert np.array_equal(ids, tr["id"])
    four = tr["id"] == 4
    moved = np.hypot(tr["x_c"][four][-1] - tr["x_c"][four][0], tr["y_c"][four][-1] - tr["y_c"][four][0])
    assert moved > 5.0, f"vehicle 4 moved only {moved} m"
    # bolder is not the scenario's own controller: the run is not the built-in one.
    plain = ss.sim(ss.Scenario.builtin("multi", duration=150.0), seed=6)
    assert np.abs(plain.trajectory["x_c"][four] - tr["x_c"][four]).max() > 1e-3
