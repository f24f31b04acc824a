"""The example of a user's own controller drives vehicle 9 in a lockstep run."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from conftest import REPO
from scentswarm_testkit import events, up_with_agent


def test_the_example_controller_drives_a_vehicle(tmp_path: Path) -> None:
    out = up_with_agent(tmp_path / "run", ["--scenario", "multi", "--controller", "exact", "--duration", "150"], 9,
                        [sys.executable, str(REPO / "agent" / "python" / "examples" / "bolder.py")])
    with open(out / "trajectory.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["id"] == "9"]
    assert len(rows) == 151
    moved = ((float(rows[-1]["x_c"]) - float(rows[0]["x_c"])) ** 2 + (float(rows[-1]["y_c"]) - float(rows[0]["y_c"])) ** 2) ** 0.5
    assert moved > 5.0, f"vehicle 9 moved only {moved} m"
    assert not [e for e in events(out) if e["event"] == "stale_stop"]
