"""Replay of a `scentswarm sim` run directory in the page."""

import csv
import json
from pathlib import Path

import pytest

from scentswarm_browser.harness import (
    Proc, binary, check_pixels, open_page, page_state, scentswarm, screenshots_dir, wait_for,
)

SCENARIO = """
name = "replay-check"
seed = 11
duration_s = 600.0
controller = "fuzzy"

[layout]
kind = "ring"
count = 10
radius_m = 20

[[faults]]
kind = "partition"
ids = [2]
start_s = 100.0
duration_s = 60.0
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("replay")
    scenario = d / "scenario-in.toml"
    scenario.write_text(SCENARIO)
    out = d / "run"
    r = scentswarm("sim", "--scenario", str(scenario), "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def viewer(run_dir, tmp_path_factory):
    p = Proc([binary("scentswarm"), "view", str(run_dir), "--http", "127.0.0.1:0"], tmp_path_factory.mktemp("logs"), "view")
    yield p
    p.stop()


def rows_at(run_dir: Path, t: float) -> dict[int, dict[str, float]]:
    with open(run_dir / "trajectory.csv") as f:
        return {int(r["id"]): {k: float(r[k]) for k in ("x_c", "y_c", "theta", "x_p", "y_p")}
                for r in csv.DictReader(f) if float(r["t"]) == t}


def test_seek_shows_the_recorded_sample(browser, run_dir, viewer):
    page = open_page(browser, viewer.url())
    wait_for("the replay to load", lambda: page_state(page)["t"] is not None)
    assert page.evaluate("scentswarm.mode") == "replay"
    t = page.evaluate("scentswarm.seek(300)")
    assert t == 300
    s = page_state(page)
    want = rows_at(run_dir, 300.0)
    assert s["t"] == 300 and len(s["vehicles"]) == len(want) == 10
    for v in s["vehicles"]:
        for k, x in want[v["id"]].items():
            assert abs(v[k] - x) <= 1e-9, (v["id"], k, v[k], x)
    # Vehicle 2 is cut off from 100 s to 160 s by the scenario's partition.
    page.evaluate("scentswarm.seek(120)")
    states = {v["id"]: v["state"] for v in page_state(page)["vehicles"]}
    assert states[2] in ("cut", "stale"), states
    assert any(f["active"] for f in page_state(page)["faults"])
    check_pixels(page, screenshots_dir() / "view-replay.png")
    assert not page.js_errors, page.js_errors


def test_the_events_are_on_the_timeline(browser, run_dir, viewer):
    page = open_page(browser, viewer.url())
    wait_for("the replay to load", lambda: page.evaluate("(scentswarm.marks || []).length") > 0)
    marks = page.evaluate("scentswarm.marks")
    kinds = {"collision", "stale_stop", "resumed", "agent_joined", "agent_left", "fault_started",
             "fault_ended", "run_resumed", "run_interrupted"}
    events = [e["t"] for e in map(json.loads, (run_dir / "events.jsonl").read_text().splitlines())
              if e["event"] in kinds]
    assert events, "the scenario's partition should have produced events"
    assert sorted(m["t"] for m in marks) == sorted(events)
    # A mark jumps there when clicked: the first fault start.
    first = next(m for m in marks if m["kind"] == "fault_started")
    page.evaluate(f"scentswarm.seek({first['t']})")
    assert page_state(page)["t"] == first["t"]
