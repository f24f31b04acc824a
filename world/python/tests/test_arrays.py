"""A run's arrays, events and metrics are its records' contents, bit for bit."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import scentswarm as ss


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> tuple[ss.Run, Path]:
    run = ss.sim(ss.Scenario.builtin("ring", agents=12, duration=40.0), seed=2)
    return run, run.save(tmp_path_factory.mktemp("ring") / "run")


def test_trajectory_holds_the_csv_columns_bit_for_bit(saved: tuple[ss.Run, Path]) -> None:
    run, d = saved
    tr = run.trajectory
    with open(d / "trajectory.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(tr) == ss.TRAJECTORY_HEADER.split(",")
    assert len(rows) == len(tr["t"]) == 12 * 41 == run.samples * len(run.ids)
    for name, col in tr.items():
        for k in (0, 1, 100, len(rows) - 1):
            text = rows[k][name]
            if name == "id":
                assert col[k] == int(text)
            elif name in ("sense_lost", "cmd_lost"):
                assert bool(col[k]) == (text == "1")
            elif text == "":
                assert math.isnan(col[k]), name
            else:
                assert float(col[k]).hex() == float(text).hex(), (name, k)
    assert tr["t"].dtype == np.float64 and tr["id"].dtype == np.uint32 and tr["cmd_lost"].dtype == np.bool_


def test_grid_is_samples_by_vehicles(saved: tuple[ss.Run, Path]) -> None:
    run, _ = saved
    x = run.grid("x_p")
    assert x.shape == (41, 12)
    assert np.array_equal(x.reshape(-1), run.trajectory["x_p"])
    with pytest.raises(ValueError, match="not a numeric column"):
        run.grid("id")


def test_events_and_metrics_are_the_files(saved: tuple[ss.Run, Path]) -> None:
    run, d = saved
    lines = [json.loads(x) for x in (d / "events.jsonl").read_text().splitlines()]
    assert run.events == lines and run.events[0]["event"] == "run_started"
    assert run.metrics == json.loads((d / "metrics.json").read_text())
    assert run.metrics["summary"]["vehicles"] == 12


def test_to_pandas_is_the_trajectory(saved: tuple[ss.Run, Path]) -> None:
    run, _ = saved
    df = run.to_pandas()
    assert list(df.columns) == ss.TRAJECTORY_HEADER.split(",") and len(df) == 12 * 41
    assert np.array_equal(df["y_c"].to_numpy(), run.trajectory["y_c"])


def test_to_pandas_without_pandas_says_how_to_get_it() -> None:
    code = ("import sys; sys.modules['pandas'] = None; import scentswarm as ss\n"
            "r = ss.sim(ss.Scenario.builtin('single', duration=3.0))\n"
            "try:\n    r.to_pandas()\nexcept ImportError as e:\n    print(e)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "pip install pandas" in out


def test_a_run_not_kept_has_its_metrics_only() -> None:
    s = ss.Scenario.builtin("multi", duration=30.0)
    lean, kept = ss.sim(s, record=False), ss.sim(s)
    assert lean.metrics == kept.metrics and lean.samples == 0
    with pytest.raises(ValueError, match="record=False"):
        lean.trajectory
