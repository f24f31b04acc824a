"""Mixed swarms: `scentswarm up --external` runs our Rust agents for vehicles
0–4 and waits for Python agents on 5–9 (started here, by PID)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import binary, free_port
from scentswarm_testkit import events, wait_for

import zenoh
from scentswarm_agent import wire

PYTHON_IDS = [5, 6, 7, 8, 9]


class Run:
    """`scentswarm up` with vehicles 5–9 external, and their Python agents."""

    def __init__(self, tmp: Path, controller: str, clock: list[str], duration: int, extra: list[str] = ()):
        self.port, self.run, self.out = free_port(), f"py{os.getpid()}x{free_port()}", tmp / "run"
        self.log = open(tmp / "up.log", "w")
        self.up = subprocess.Popen(
            [binary("scentswarm"), "up", "--scenario", "multi", "--controller", controller, "--duration", str(duration),
             *clock, "--external", ",".join(map(str, PYTHON_IDS)), "--run", self.run, "--port", str(self.port),
             "--rest", "none", "--view", "none", "--out", str(self.out), *extra],
            stdout=self.log, stderr=subprocess.STDOUT)
        self.agents = {}
        for i in PYTHON_IDS:
            self.agents[i] = subprocess.Popen(
                [sys.executable, "-m", "scentswarm_agent", "--run", self.run, "--id", str(i), "--controller", controller,
                 "--connect", f"tcp/127.0.0.1:{self.port}"],
                stdout=open(tmp / f"py{i}.log", "w"), stderr=subprocess.STDOUT)

    def wait(self, timeout: float) -> int:
        try:
            return self.up.wait(timeout)
        finally:
            self.stop()

    def stop(self) -> None:
        if self.up.poll() is None:
            os.kill(self.up.pid, signal.SIGINT)
            self.up.wait(30)
        for p in self.agents.values():
            if p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
                os.kill(p.pid, signal.SIGTERM)
                p.wait(10)

    def text(self) -> str:
        self.log.flush()
        return (self.out.parent / "up.log").read_text()

    def events(self) -> list[dict]:
        return events(self.out)


def positions(path: Path) -> list[tuple[float, float]]:
    with open(path, newline="") as f:
        return [(float(r["x_c"]), float(r["y_c"])) for r in csv.DictReader(f)]


@pytest.mark.parametrize("controller", ["exact", "fuzzy"])
def test_a_lockstep_mixed_swarm_equals_sim(tmp_path: Path, controller: str) -> None:
    r = Run(tmp_path, controller, ["--clock", "lockstep"], 300)
    assert r.wait(300) == 0, r.text()
    text = r.text()
    for i in PYTHON_IDS:
        how = [line for line in text.splitlines() if f" --id {i} " in line]
        assert len(how) == 2 and "python -m scentswarm_agent" in how[0] and "/agent --run" in how[1], \
            f"up should say once how to start agent {i} in Python and once in Rust: {how}"
    assert "ticks/s (lockstep)" in text, "up's summary lacks the run's pace"
    assert "overshoot" in text and "overshoot            -" not in text, text
    sim = tmp_path / "sim"
    subprocess.run([binary("scentswarm"), "sim", "--scenario", "multi", "--controller", controller, "--duration", "300",
                    "--out", str(sim)], check=True, capture_output=True)
    got, want = positions(r.out / "trajectory.csv"), positions(sim / "trajectory.csv")
    assert len(got) == len(want) == 301 * 10
    worst = max(max(abs(a[0] - b[0]), abs(a[1] - b[1])) for a, b in zip(got, want))
    assert worst <= 1e-6, f"{controller}: the mixed run is {worst} m from sim"


def test_a_realtime_mixed_swarm_completes_without_collision(tmp_path: Path) -> None:
    r = Run(tmp_path, "fuzzy", ["--clock", "realtime", "--speed", "10"], 300)
    assert r.wait(120) == 0, r.text()
    m = json.loads((r.out / "metrics.json").read_text())
    assert m["summary"]["collisions"] == 0
    assert not any(e["event"] == "stale_stop" for e in r.events())


def test_a_python_agent_that_stops_answering_is_stopped_and_resumes(tmp_path: Path) -> None:
    r = Run(tmp_path, "exact", ["--clock", "realtime", "--speed", "2"], 60)
    try:
        # The run starts when every agent has joined; then pause vehicle 7's agent
        # (shorter than Zenoh's lease, so its token stays) and let it go on.
        deadline = time.monotonic() + 60
        while "run_started" not in ((r.out / "events.jsonl").read_text() if (r.out / "events.jsonl").exists() else ""):
            assert time.monotonic() < deadline, r.text()
            time.sleep(0.2)
        time.sleep(3)
        os.kill(r.agents[7].pid, signal.SIGSTOP)
        time.sleep(4)
        os.kill(r.agents[7].pid, signal.SIGCONT)
        assert r.up.wait(120) == 0, r.text()
    finally:
        r.stop()
    ev = [e for e in r.events() if e.get("id") == 7]
    kinds = [e["event"] for e in ev]
    assert "stale_stop" in kinds and "resumed" in kinds, kinds
    assert kinds.index("stale_stop") < kinds.index("resumed")
    assert not any(e["event"] == "agent_left" for e in ev), "the pause was longer than the lease"


def test_bad_commands_are_counted_and_change_nothing(tmp_path: Path) -> None:
    r = Run(tmp_path, "exact", ["--clock", "lockstep"], 3000)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{r.port}"]))
    good = wire.encode(wire.Cmd(6, 0, 0.4, -0.4))
    bad = [
        wire.encode(wire.Cmd(5, 2, 0.4, 0.4)),  # for another vehicle
        good[:-1] + bytes([good[-1] ^ 1]),  # a bad checksum
        good,  # a stale tick (0, long answered)
        wire.encode(wire.Cmd(6, 2**40, 0.4, 0.4)),  # a tick from the future
    ]
    link = None
    try:
        deadline = time.monotonic() + 60
        while True:  # the world's router may not listen yet
            try:
                session = zenoh.open(conf)
                break
            except zenoh.ZError:
                assert time.monotonic() < deadline, r.text()
                time.sleep(0.2)
        with session as s:
            key, state_key = f"swarm/{r.run}/cmd/6", f"swarm/{r.run}/world/state"
            def state() -> dict | None:
                replies = [json.loads(x.ok.payload.to_bytes()) for x in s.get(state_key, timeout=3) if x.ok is not None]
                return replies[0] if replies else None

            # Only once tick 0 is answered is a Cmd for tick 0 stale (before, it is a command).
            while (st := state()) is None or st["tick"] < 5:
                assert time.monotonic() < deadline, r.text()
                time.sleep(0.05)
            while time.monotonic() < deadline:
                for b in bad:
                    s.put(key, b)
                link = state()["vehicles"][6]["link"]
                if link["cmd_rejected"] >= 3 and link["cmd_duplicate"] >= 1:
                    break
                time.sleep(0.05)
        assert r.wait(600) == 0, r.text()
    finally:
        r.stop()
    assert link is not None and link["cmd_rejected"] >= 3 and link["cmd_duplicate"] >= 1, link
    sim = tmp_path / "sim"
    subprocess.run([binary("scentswarm"), "sim", "--scenario", "multi", "--controller", "exact", "--duration", "3000",
                    "--out", str(sim)], check=True, capture_output=True)
    # Python's sine and cosine may differ from Rust's in the last bit: the run
    # matches sim to rounding, where one applied bad command would move metres.
    got, want = positions(r.out / "trajectory.csv"), positions(sim / "trajectory.csv")
    assert len(got) == len(want)
    worst = max(max(abs(a[0] - b[0]), abs(a[1] - b[1])) for a, b in zip(got, want))
    assert worst <= 1e-6, f"the bad commands changed the run ({worst} m)"


def test_a_python_agent_started_before_its_router_waits_for_it(tmp_path: Path) -> None:
    """As a host's agents may: the agent comes first, the router seconds later, and the run completes."""
    port = free_port()
    run = f"late{os.getpid()}x{port}"
    agent = subprocess.Popen(
        [sys.executable, "-m", "scentswarm_agent", "--run", run, "--id", "5", "--controller", "exact",
         "--connect", f"tcp/127.0.0.1:{port}"],
        stdout=open(tmp_path / "agent.log", "w"), stderr=subprocess.STDOUT)
    try:
        log = tmp_path / "agent.log"
        wait_for("the agent to find no router and wait", lambda: "no router answers" in log.read_text(), timeout=30)
        assert agent.poll() is None, log.read_text()
        up = subprocess.run(
            [binary("scentswarm"), "up", "--scenario", "multi", "--controller", "exact", "--duration", "30",
             "--clock", "lockstep", "--external", "5", "--run", run, "--port", str(port), "--rest", "none",
             "--view", "none", "--out", str(tmp_path / "run")],
            capture_output=True, text=True, timeout=120)
        assert up.returncode == 0, up.stderr
        assert len(positions(tmp_path / "run" / "trajectory.csv")) == 31 * 10
    finally:
        if agent.poll() is None:
            os.kill(agent.pid, signal.SIGTERM)
            agent.wait(10)


def test_a_python_agent_whose_router_never_comes_says_so() -> None:
    where = f"tcp/127.0.0.1:{free_port()}"
    p = subprocess.run(
        [sys.executable, "-m", "scentswarm_agent", "--id", "0", "--controller", "fuzzy", "--connect", where,
         "--connect-timeout-s", "2"],
        capture_output=True, text=True, timeout=60)
    assert p.returncode == 1, p.stderr
    assert f"scentswarm-agent: cannot reach a Zenoh router at {where} within 2 s" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    bad = subprocess.run([sys.executable, "-m", "scentswarm_agent", "--id", "0", "--controller", "fuzzy",
                          "--connect-timeout-s", "nan"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--connect-timeout-s nan" in bad.stderr, bad.stderr
