"""A secure run (`up --secure --ros2-drive 4`): vehicle 4's driver uses its
agent's credentials; a client with vehicle 3's floods vehicle 4's cmd_vel
with full-speed spins, and none of them reaches the vehicle. The same flood
without access control does reach it (so the check can fail)."""

from __future__ import annotations

import json
import math
import struct
import subprocess
import threading
import time
from pathlib import Path

import zenoh
from scentswarm_testkit import binary, wait_for

from scentswarm_ros2_checks import JAZZY_HASHES, Driver, Swarm, by_id, trajectory, write_msgdir

TWIST_KEY = "0/vehicle_4/cmd_vel/geometry_msgs::msg::dds_::Twist_/" + JAZZY_HASHES["geometry_msgs/msg/Twist"]
SPIN = b"\x00\x01\x00\x00" + struct.pack("<6d", 0.0, 0, 0, 0, 0, 0.45 * 2 / 0.58)


def config(secure: Path | None, who: str, endpoint: str) -> zenoh.Config:
    if secure is not None:
        return zenoh.Config.from_file(str(secure / f"{who}.json5"))
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", f'["{endpoint}"]')
    return c


def flooded(tmp_path: Path, secure_run: bool) -> tuple[float, dict, int, float]:
    """A lockstep run with vehicle 4 driven and flooded; vehicle 4's largest
    distance from sim's, its agent's drive report mid-run, the spins sent,
    and how far it got from its start."""
    msgdir = write_msgdir(tmp_path / "msg")
    swarm = Swarm(tmp_path, ["--scenario", "multi", "--controller", "exact", "--clock", "lockstep", "--duration",
                             "300", "--ros2-drive", "4", "--ros2-wait-ms", "1000",
                             *(["--secure"] if secure_run else [])])
    secure = swarm.out / "secure" if secure_run else None
    env = {}
    if secure is not None:
        wait_for("the run's credentials", lambda: all((secure / f"{w}.json5").exists()
                                                      for w in ("agent-4", "agent-3", "observer")), timeout=30)
        env["ZENOH_SESSION_CONFIG_URI"] = str(secure / "agent-4.json5")
    driver = Driver(tmp_path, swarm.port, msgdir, env=env)
    stop, sent, states = threading.Event(), [0], []

    def intrude() -> None:
        s = wait_for("the intruder's session", lambda: zenoh.open(config(secure, "agent-3", swarm.endpoint)),
                     timeout=30, every=0.5)
        while not stop.is_set():
            s.put(TWIST_KEY, SPIN)
            sent[0] += 1
            time.sleep(0.001)
        s.close()

    intruder = threading.Thread(target=intrude)
    intruder.start()
    try:
        watcher = wait_for("the observer's session", lambda: zenoh.open(config(secure, "observer", swarm.endpoint)),
                           timeout=30, every=0.5)

        def agent_4():
            for r in watcher.get(f"swarm/{swarm.run}/agent/4/state", timeout=2.0):
                if r.ok is not None:
                    st = json.loads(r.ok.payload.to_bytes())
                    return st if st.get("ros2", {}).get("drive", {}).get("twists", 0) >= 20 and sent[0] >= 200 else None
            return None

        states.append(wait_for("vehicle 4 driven while the intruder floods", agent_4, timeout=120))
        watcher.close()
        assert swarm.wait(300) == 0, swarm.text()
    finally:
        stop.set()
        intruder.join(30)
        swarm.stop()
        driver.stop()
    sim = tmp_path / "sim"
    subprocess.run([binary("scentswarm"), "sim", "--scenario", "multi", "--controller", "exact", "--duration", "300",
                    "--out", str(sim)], check=True, capture_output=True)
    got, want = by_id(trajectory(swarm.out), 4), by_id(trajectory(sim), 4)
    assert len(got) == len(want) == 301
    worst = max(max(abs(float(a["x_c"]) - float(b["x_c"])), abs(float(a["y_c"]) - float(b["y_c"])))
                for a, b in zip(got, want))
    moved = math.dist((float(got[0]["x_c"]), float(got[0]["y_c"])), (float(got[-1]["x_c"]), float(got[-1]["y_c"])))
    return worst, states[0]["ros2"]["drive"], sent[0], moved


def test_another_vehicles_credentials_cannot_drive_vehicle_4(tmp_path: Path) -> None:
    worst, drive, sent, moved = flooded(tmp_path, secure_run=True)
    assert sent >= 200 and moved > 1
    assert worst <= 1e-6, f"vehicle 4 is {worst} m from sim's: a forged Twist got through"
    assert drive["refused"] == 0 and drive["twists"] >= 20, drive


def test_without_access_control_the_same_flood_drives_it(tmp_path: Path) -> None:
    worst, drive, sent, _ = flooded(tmp_path, secure_run=False)
    assert sent >= 200
    assert worst > 1e-3, f"the flood did not reach vehicle 4 ({worst} m from sim's): the secure check proves nothing"
    assert drive["refused"] == 0, drive
