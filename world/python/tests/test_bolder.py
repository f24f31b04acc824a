"""One function, two ways: `bolder` (agent/python/examples/bolder.py) on
vehicle 4 in process gives the run a lockstep `scentswarm up --external 4`
gives with bolder.py driving vehicle 4 as an agent process over Zenoh."""

from __future__ import annotations

import csv
import importlib.util
import sys
from pathlib import Path

import numpy as np
from conftest import REPO
from scentswarm_testkit import up_with_agent

import scentswarm as ss

EXAMPLE = REPO / "agent" / "python" / "examples" / "bolder.py"


def bolder():
    spec = importlib.util.spec_from_file_location("bolder_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.bolder


def lockstep(tmp_path: Path) -> Path:
    return up_with_agent(tmp_path / "up", ["--scenario", "multi", "--duration", "150", "--seed", "6"], 4,
                         [sys.executable, str(EXAMPLE)])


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
