"""The live Foxglove WebSocket bridge of `scentswarm up --foxglove`: a client of
the protocol subscribes to /tf and /metrics during a run, and the positions it
decodes are those `world/state` reports (through Zenoh's REST plugin) for the
same samples."""

from __future__ import annotations

import json
import urllib.request
from pathlib import Path

from scentswarm_recordings.foxglove_ws import Client
from scentswarm_recordings.harness import Proc, binary, free_port, wait_for


def world_state(rest: int, run: str) -> dict | None:
    with urllib.request.urlopen(f"http://127.0.0.1:{rest}/swarm/{run}/world/state", timeout=5) as r:
        replies = json.loads(r.read())
    return replies[0]["value"] if replies else None


def test_foxglove_sees_the_swarm_move_as_world_state_says(tmp_path: Path) -> None:
    port, rest, fox = free_port(), free_port(), free_port()
    run = f"fox{port}"
    up = Proc(
        [binary("scentswarm"), "up", "--scenario", "multi", "--duration", "120", "--clock", "realtime",
         "--speed", "2", "--run", run, "--port", str(port), "--rest", f"127.0.0.1:{rest}", "--view", "none",
         "--foxglove", f"127.0.0.1:{fox}", "--out", str(tmp_path / "run")],
        tmp_path / "logs",
        "up",
    )
    try:
        wait_for("the bridge's address", lambda: f"ws://127.0.0.1:{fox}" in up.text(), timeout=60)
        client = wait_for("a connection to the bridge", lambda: Client(f"ws://127.0.0.1:{fox}"), timeout=30)
        try:
            client.wait_topics(["/tf", "/metrics", "/scene", "/events"], timeout=60)
            client.subscribe(["/tf", "/metrics"])
            positions: dict[int, dict[str, tuple[float, float]]] = {}
            states: list[dict] = []  # asked as frames arrive; the world may be a sample ahead
            last_tf = None
            matched, decoded = 0, 0
            while matched < 10:
                topic, _, msg = client.next_message(timeout=20)
                if topic == "/tf":
                    decoded += 1
                    last_tf = {t.child_frame_id: (t.translation.x, t.translation.y) for t in msg.transforms}
                    assert len(last_tf) == 10
                    continue
                if last_tf is None:
                    continue
                # /metrics of the same sample follows its /tf and carries the tick.
                positions[msg["tick"]] = last_tf
                state = world_state(rest, run)
                if state is not None:
                    states.append(state)
                for state in list(states):
                    ticks = {v["tick"] for v in state["vehicles"]}
                    if not ticks <= positions.keys():
                        continue
                    states.remove(state)
                    for v in state["vehicles"]:  # the pose is flattened into the vehicle's report
                        seen = positions[v["tick"]][f"vehicle_{v['id']}"]
                        assert abs(seen[0] - v["x_c"]) <= 1e-9 and abs(seen[1] - v["y_c"]) <= 1e-9, (v, seen)
                    matched += 1
            assert decoded >= 10
        finally:
            client.close()
    finally:
        code = up.stop()
    assert code in (0, 130), up.text()


def test_in_a_secure_run_the_bridge_needs_only_the_observers_credentials(tmp_path: Path) -> None:
    port, fox = free_port(), free_port()
    run, out = f"foxsec{port}", tmp_path / "run"
    up = Proc(
        [binary("scentswarm"), "up", "--secure", "--run", run, "--port", str(port), "--rest", "none",
         "--view", "none", "--speed", "4", "--duration", "600", "--out", str(out)],
        tmp_path / "logs",
        "up",
    )
    bridge = None
    try:
        observer = out / "secure" / "observer.json5"
        wait_for("the secure run's credentials", observer.is_file, timeout=60)
        bridge = Proc(
            [binary("scentswarm"), "view", "--run", run, "--connect", f"tcp/127.0.0.1:{port}",
             "--zenoh-config", str(observer), "--http", "127.0.0.1:0", "--foxglove", f"127.0.0.1:{fox}"],
            tmp_path / "logs",
            "bridge",
        )
        wait_for("the bridge's address", lambda: f"ws://127.0.0.1:{fox}" in bridge.text(), timeout=60)
        client = wait_for("a connection to the bridge", lambda: Client(f"ws://127.0.0.1:{fox}"), timeout=30)
        try:
            client.wait_topics(["/tf"], timeout=60)
            client.subscribe(["/tf"])
            for _ in range(3):
                topic, _, msg = client.next_message(timeout=20)
                assert topic == "/tf" and len(msg.transforms) == 10
        finally:
            client.close()
    finally:
        if bridge is not None:
            bridge.stop()
        up.stop()
