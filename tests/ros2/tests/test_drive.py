"""Vehicle 4 driven by a ROS 2 node written with zenoh-ros2-sdk
(`scentswarm up --ros2-drive 4`): in lockstep it moves as the exact law moves
it in `scentswarm sim`; its driver killed, it holds, stops, and moves again
when the driver comes back; bad messages on its cmd_vel are counted and never
applied."""

from __future__ import annotations

import json
import math
import struct
import subprocess
from pathlib import Path

import pytest
import zenoh
from scentswarm_testkit import binary, wait_for

from scentswarm_ros2_checks import JAZZY_HASHES, Driver, Swarm, by_id, trajectory, write_msgdir

TWIST_KEY = "0/vehicle_4/cmd_vel/geometry_msgs::msg::dds_::Twist_/" + JAZZY_HASHES["geometry_msgs/msg/Twist"]
V_MAX = 0.45


@pytest.fixture(scope="module")
def msgdir(tmp_path_factory) -> Path:
    return write_msgdir(tmp_path_factory.mktemp("msg"))


def client(endpoint: str) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
    return zenoh.open(conf)


def positions(rows) -> list[tuple[float, float]]:
    return [(float(r["x_c"]), float(r["y_c"])) for r in rows]


def test_a_ros_2_node_drives_vehicle_4_as_the_exact_law(tmp_path: Path, msgdir: Path) -> None:
    # A second for each Twist (below the world's 2 s deadline): a machine
    # busy with other work must not turn a late answer into a held one.
    swarm = Swarm(tmp_path, ["--scenario", "multi", "--controller", "exact", "--clock", "lockstep", "--duration",
                             "200", "--ros2-drive", "4", "--ros2-wait-ms", "1000"])
    driver = Driver(tmp_path, swarm.port, msgdir)
    try:
        assert swarm.wait(300) == 0, swarm.text()
    finally:
        swarm.stop()
        driver.stop()
    assert driver.answered() >= 200, driver.log.read_text()
    sim = tmp_path / "sim"
    subprocess.run([binary("scentswarm"), "sim", "--scenario", "multi", "--controller", "exact", "--duration", "200",
                    "--out", str(sim)], check=True, capture_output=True)
    got, want = trajectory(swarm.out), trajectory(sim)
    assert len(got) == len(want) == 201 * 10
    for vehicle in range(10):
        a, b = positions(by_id(got, vehicle)), positions(by_id(want, vehicle))
        worst = max(max(abs(p[0] - q[0]), abs(p[1] - q[1])) for p, q in zip(a, b))
        assert worst <= 1e-6, f"vehicle {vehicle} is {worst} m from sim's"
    moved = positions(by_id(got, 4))
    assert math.dist(moved[0], moved[-1]) > 1.0, "vehicle 4 did not move"


def test_its_driver_killed_the_vehicle_holds_stops_and_moves_again(tmp_path: Path, msgdir: Path) -> None:
    swarm = Swarm(tmp_path, ["--scenario", "multi", "--controller", "exact", "--clock", "lockstep", "--duration",
                             "300", "--ros2-drive", "4"])
    driver = Driver(tmp_path, swarm.port, msgdir)
    again = None
    try:
        wait_for("the driver's 60th answer", lambda: driver.answered() >= 60, timeout=120)
        driver.kill()
        # With no driver each tick waits --ros2-wait-ms (250) for a Twist; the
        # vehicle holds the last one for 3 samples, then stops: bring the
        # driver back once the agent says it has stopped and the world has
        # taken 4 samples more, so that the stop lasts at least that long.
        with client(swarm.endpoint) as s:
            def reply(selector: str) -> dict | None:
                for r in s.get(selector, timeout=2.0):
                    if r.ok is not None:
                        return json.loads(r.ok.payload.to_bytes())
                return None

            def drive_state() -> str | None:
                st = reply(f"swarm/{swarm.run}/agent/4/state")
                return st and (st.get("ros2") or {}).get("drive", {}).get("state")

            def tick() -> int:
                st = reply(f"swarm/{swarm.run}/world/state?vehicles=none")
                return st["tick"] if st else -1

            wait_for("vehicle 4 stopped without its driver", lambda: drive_state() == "stopped", timeout=60)
            stopped_at = tick()
            assert stopped_at >= 0, "the world answers"
            wait_for("4 samples of vehicle 4 stopped", lambda: tick() >= stopped_at + 4, timeout=60)
            assert drive_state() == "stopped", "vehicle 4 moved without a driver"
        again = Driver(tmp_path, swarm.port, msgdir, "driver-again")
        assert swarm.wait(300) == 0, swarm.text()
    finally:
        swarm.stop()
        driver.stop()
        if again is not None:
            again.stop()
    assert again.answered() > 50, again.log.read_text()
    rows = by_id(trajectory(swarm.out), 4)
    u = [(float(r["u1"]), float(r["u2"])) for r in rows]
    stopped = [k for k, w in enumerate(u) if w == (0.0, 0.0)]
    assert stopped, "vehicle 4 never stopped"
    first, last = stopped[0], stopped[-1]
    assert stopped == list(range(first, last + 1)), f"one stop, not several: {stopped}"
    assert last - first >= 3, f"stopped for {last - first + 1} samples only"
    # Held for --ros2-hold-samples (3) samples: the last Twist that came, repeated.
    held = u[first - 4:first]
    assert len(set(held)) == 1 and held[0] != (0.0, 0.0), f"the 4 samples before the stop: {held}"
    # Standing while stopped, moving again after.
    at = positions(rows)
    assert math.dist(at[first + 1], at[last]) < 1e-12, "the stopped vehicle moved"
    assert u[last + 1] != (0.0, 0.0) and math.dist(at[last + 1], at[-1]) > 0.1, "it did not move again"
    log = (swarm.out / "logs" / "agent-4.log")
    text = log.read_text() if log.exists() else ""
    assert "panicked" not in text, text


def cdr(*six: float) -> bytes:
    return b"\x00\x01\x00\x00" + struct.pack("<6d", *six)


def test_bad_twists_are_counted_and_never_applied(tmp_path: Path, msgdir: Path) -> None:
    swarm = Swarm(tmp_path, ["--scenario", "multi", "--controller", "exact", "--clock", "realtime", "--speed", "2",
                             "--duration", "40", "--ros2-drive", "4"])
    driver = Driver(tmp_path, swarm.port, msgdir)
    session = None
    try:
        wait_for("the driver's 5th answer", lambda: driver.answered() >= 5, timeout=120)
        session = client(swarm.endpoint)
        bad = [
            cdr(0.1, 0, 0, 0, 0, 0.2)[:30],                 # truncated
            b"\x00\x00\x00\x00" + cdr(0.1, 0, 0, 0, 0, 0.2)[4:],  # big-endian header
            cdr(float("nan"), 0, 0, 0, 0, 0),                 # NaN
            cdr(1e9, 0, 0, 0, 0, 1e9),                        # huge
            b"",                                              # empty
        ]
        for b in bad:
            session.put(TWIST_KEY, b)
        state_key = f"swarm/{swarm.run}/agent/4/state"

        def refused():
            for r in session.get(state_key, timeout=2.0):
                if r.ok is not None:
                    st = json.loads(r.ok.payload.to_bytes())
                    d = st["ros2"]["drive"]
                    return st if d["refused"] >= len(bad) else None
            return None

        st = wait_for("agent 4 to count the bad Twists", refused, timeout=30)
        assert st["ros2"]["mode"] == "ros2-drive" and st["ros2"]["node"] == "vehicle_4"
        assert st["ros2"]["drive"]["refused"] == len(bad), st
        assert st["ros2"]["drive"]["twists"] >= 5, st
        assert st["implementation"].startswith("ros2 /vehicle_4/cmd_vel"), st
        assert swarm.wait(120) == 0, swarm.text()
    finally:
        swarm.stop()
        driver.stop()
        if session is not None:
            session.close()
    for r in by_id(trajectory(swarm.out), 4):
        u1, u2 = float(r["u1"]), float(r["u2"])
        assert math.isfinite(u1) and math.isfinite(u2) and max(abs(u1), abs(u2)) <= V_MAX, r
