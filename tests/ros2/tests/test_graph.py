"""A running swarm seen as a ROS 2 graph by clients that are not ours: every
message decoded by rosbags' ROS 2 Jazzy type store and compared with
trajectory.csv, every attachment checked as rmw_zenoh writes it, and
zenoh-ros2-sdk discovering the nodes and topics through the liveliness tokens
(with ROS 2 Jazzy's type hashes) and subscribing to /tf, an odometry topic and
the latched /goal."""

from __future__ import annotations

import json
import math
import threading
import time
import tomllib
from collections import defaultdict
from pathlib import Path

import pytest
import xxhash
import zenoh
from scentswarm_testkit import wait_for

from scentswarm_ros2_checks import (
    JAZZY_HASHES, SENSE, STANDARD, Swarm, by_id, ros_type_of_dds, sdk, trajectory, typestore, write_msgdir,
)

N = 10
VEHICLES = [f"vehicle_{i}" for i in range(N)]
WHEEL_BASE = 0.58  # the paper's, the multi scenario's


@pytest.fixture(scope="module")
def msgdir(tmp_path_factory) -> Path:
    return write_msgdir(tmp_path_factory.mktemp("msg"))


class Raw:
    """Every sample on domain 0 (`0/**`), with its attachment, and every
    rmw_zenoh liveliness token, on a plain Zenoh session."""

    def __init__(self, endpoint: str):
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
        self.session = zenoh.open(conf)
        self.samples: list[tuple[str, bytes, bytes | None]] = []
        self.lock = threading.Lock()
        self.sub = self.session.declare_subscriber("0/**", self._on)

    def _on(self, s) -> None:
        att = s.attachment.to_bytes() if s.attachment is not None else None
        with self.lock:
            self.samples.append((str(s.key_expr), s.payload.to_bytes(), att))

    def tokens(self) -> list[str]:
        return [str(r.ok.key_expr) for r in self.session.liveliness().get("@ros2_lv/0/**", timeout=2.0) if r.ok]

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


def gid_of(token: str) -> bytes:
    h = xxhash.xxh3_128_intdigest(token.encode())
    return (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


def yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def same_angle(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


def test_the_swarm_is_a_ros_2_graph(tmp_path: Path, msgdir: Path) -> None:
    swarm = Swarm(tmp_path, ["--scenario", "multi", "--controller", "exact", "--clock", "realtime", "--speed", "4",
                             "--duration", "60"])
    raw = None
    try:
        ros = sdk(swarm.port, msgdir)
        # Discovery through the liveliness tokens, as `ros2 topic list -t` does it.
        want_topics = {"/tf", "/clock", "/goal", *(f"/vehicle_{i}/{leaf}" for i in range(N)
                                                   for leaf in ("odom", "cmd_vel", "sense"))}
        topics = wait_for("the swarm's topics", lambda: (
            t := dict(ros.get_topic_names_and_types(router_port=swarm.port, timeout=1.0))) and want_topics <= set(t)
            and t, timeout=60)
        assert topics["/tf"] == ["tf2_msgs/msg/TFMessage"]
        assert topics["/clock"] == ["rosgraph_msgs/msg/Clock"]
        assert topics["/goal"] == ["geometry_msgs/msg/PointStamped"]
        assert topics["/vehicle_3/odom"] == ["nav_msgs/msg/Odometry"]
        assert topics["/vehicle_3/cmd_vel"] == ["geometry_msgs/msg/Twist"]
        assert topics["/vehicle_3/sense"] == [SENSE]
        # `ros2 topic info -v`: who publishes, with which hash and QoS.
        store = typestore()
        for topic, node, ros_type, qos in [
            ("/tf", "scentswarm_world", "tf2_msgs/msg/TFMessage", "::,100:,:,:,,"),
            ("/clock", "scentswarm_world", "rosgraph_msgs/msg/Clock", "::,10:,:,:,,"),
            ("/goal", "scentswarm_world", "geometry_msgs/msg/PointStamped", ":1:,1:,:,:,,"),
            ("/vehicle_3/odom", "scentswarm_world", "nav_msgs/msg/Odometry", "::,10:,:,:,,"),
            ("/vehicle_3/cmd_vel", "vehicle_3", "geometry_msgs/msg/Twist", "::,10:,:,:,,"),
            ("/vehicle_3/sense", "vehicle_3", SENSE, "::,10:,:,:,,"),
        ]:
            info = ros.get_topic_info(topic, router_port=swarm.port, timeout=1.0, verbose=True)
            assert info is not None and info.publisher_count == 1, (topic, info)
            p = info.publishers[0]
            assert (p.node_name.lstrip("/"), p.topic_type, p.qos) == (node, ros_type, qos), (topic, p)
            # The hash ROS 2 Jazzy has (standard types), and rosbags' own computation (every type).
            assert p.type_hash == JAZZY_HASHES.get(ros_type, p.type_hash), (topic, p.type_hash)
            assert p.type_hash == store.hash_rihs01(ros_type), (topic, p.type_hash)
        # `ros2 node list`: the world and every vehicle.
        raw = wait_for("the world's router", lambda: Raw(swarm.endpoint), timeout=30, every=0.5)
        tokens = raw.tokens()
        nodes = {t.split("/")[8] for t in tokens if t.split("/")[5] == "NN"}
        assert {"scentswarm_world", *VEHICLES} <= nodes, nodes

        # Subscriptions made by zenoh-ros2-sdk: their keys carry the hashes the
        # SDK computes itself from the .msg files, so a message arriving means
        # the keys agree.
        got = defaultdict(list)
        subs = [ros.ROS2Subscriber(topic=t, msg_type=ty, callback=lambda m, t=t: got[t].append(m),
                                   router_port=swarm.port)
                for t, ty in [("/tf", "tf2_msgs/msg/TFMessage"), ("/vehicle_3/odom", "nav_msgs/msg/Odometry")]]
        goal = []
        subs.append(ros.ROS2Subscriber(topic="/goal", msg_type="geometry_msgs/msg/PointStamped",
                                       callback=goal.append, router_port=swarm.port,
                                       qos=ros.qos.QosProfile(durability=ros.qos.QosDurability.TRANSIENT_LOCAL,
                                                              history_depth=1)))
        wait_for("the SDK's samples of /tf and odometry", lambda: len(got["/tf"]) >= 5 and
                 len(got["/vehicle_3/odom"]) >= 5, timeout=60)
        assert len(goal) == 1, "a late joiner of the latched /goal gets it once"
        assert swarm.wait(120) == 0, swarm.text()
        for s in subs:
            s.close()
    finally:
        swarm.stop()
        if raw is not None:
            raw.close()

    rows = trajectory(swarm.out)
    at = {(round(float(r["t"]), 6), int(r["id"])): r for r in rows}
    scenario = tomllib.loads((swarm.out / "scenario.toml").read_text())
    assert goal[0].header.frame_id == "map"
    assert (goal[0].point.x, goal[0].point.y) == (scenario["goal"]["x_m"], scenario["goal"]["y_m"])

    # The SDK's own decoding (rosbags underneath) of /tf and /vehicle_3/odom.
    for tf in got["/tf"]:
        assert [t.child_frame_id for t in tf.transforms] == VEHICLES
        for t in tf.transforms:
            stamp = t.header.stamp.sec + t.header.stamp.nanosec * 1e-9
            r = at[(round(stamp, 6), int(t.child_frame_id.split("_")[1]))]
            assert t.header.frame_id == "map"
            assert abs(t.transform.translation.x - float(r["x_c"])) <= 1e-9
            assert abs(t.transform.translation.y - float(r["y_c"])) <= 1e-9
            assert same_angle(yaw(t.transform.rotation), float(r["theta"])) <= 1e-9

    # Every raw sample, decoded field by field by rosbags' Jazzy store.
    seen_types, per_key = set(), defaultdict(list)
    publishers = {}
    for t in tokens:
        parts = t.split("/")
        if parts[5] == "MP":
            topic = parts[9].replace("%", "/")
            publishers[f"0{topic}/{parts[10]}/{parts[11]}"] = t
    for key, payload, att in raw.samples:
        if "/@adv/" in key:
            continue
        dds, hash_ = key.split("/")[-2:]
        ros_type = ros_type_of_dds(dds)
        seen_types.add(ros_type)
        m = store.deserialize_cdr(payload, ros_type)
        # rmw_zenoh's attachment: seq, source timestamp, GID length 16, the GID of the publisher's token.
        assert att is not None and len(att) == 33 and att[16] == 16, (key, att)
        seq = int.from_bytes(att[:8], "little", signed=True)
        ts = int.from_bytes(att[8:16], "little", signed=True)
        assert abs(ts / 1e9 - time.time()) < 600, (key, ts)
        assert att[17:] == gid_of(publishers[key]), key
        per_key[key].append(seq)
        if ros_type == "nav_msgs/msg/Odometry":
            stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            vid = int(m.child_frame_id.split("_")[1])
            r = at[(round(stamp, 6), vid)]
            assert m.header.frame_id == "map" and key.startswith(f"0/vehicle_{vid}/odom/")
            assert abs(m.pose.pose.position.x - float(r["x_c"])) <= 1e-9
            assert abs(m.pose.pose.position.y - float(r["y_c"])) <= 1e-9
            assert m.pose.pose.position.z == 0.0
            assert same_angle(yaw(m.pose.pose.orientation), float(r["theta"])) <= 1e-9
            u1, u2 = float(r["u1"]), float(r["u2"])
            assert abs(m.twist.twist.linear.x - 0.5 * (u1 + u2)) <= 1e-12
            assert abs(m.twist.twist.angular.z - (u2 - u1) / WHEEL_BASE) <= 1e-12
            assert not m.pose.covariance.any() and not m.twist.covariance.any()
        elif ros_type == "rosgraph_msgs/msg/Clock":
            assert m.clock.nanosec < 1_000_000_000
        elif ros_type == "tf2_msgs/msg/TFMessage":
            assert len(m.transforms) == N
        elif ros_type == "geometry_msgs/msg/Twist":
            vid = int(key.split("/")[1].split("_")[1])
            assert abs(m.linear.y) + abs(m.linear.z) + abs(m.angular.x) + abs(m.angular.y) == 0.0
            speeds = [abs(m.linear.x - 0.5 * WHEEL_BASE * m.angular.z), abs(m.linear.x + 0.5 * WHEEL_BASE * m.angular.z)]
            assert max(speeds) <= 0.45 + 1e-9, (vid, speeds)
        elif ros_type == SENSE:
            vid = int(key.split("/")[1].split("_")[1])
            r = at.get((float(m.tick), vid))
            assert r is not None, (vid, m.tick)
            assert abs(m.goal_bearing - float(r["phi"])) <= 1e-12, (vid, m.tick)
            if m.neighbour_seen:
                assert abs(m.neighbour_range - float(r["range"])) <= 1e-12
                assert abs(m.neighbour_bearing - float(r["alpha"])) <= 1e-12
            else:
                assert (m.neighbour_range, m.neighbour_bearing) == (0.0, 0.0) and r["range"] == ""
    assert seen_types == {*STANDARD, SENSE} - {"geometry_msgs/msg/PointStamped"}, seen_types
    for key, seqs in per_key.items():
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), f"{key}: sequence numbers {seqs[:10]}"
    assert by_id(rows, 3), "the run wrote trajectory.csv"


def test_ros2_off_declares_nothing(tmp_path: Path) -> None:
    swarm = Swarm(tmp_path, ["--scenario", "single", "--clock", "realtime", "--speed", "4", "--duration", "20",
                             "--ros2", "off"])
    raw = None
    try:
        raw = wait_for("the world's router", lambda: Raw(swarm.endpoint), timeout=30, every=0.5)
        # Once the router holds every agent's alive token and the world has
        # taken three samples, a ROS 2 node would have declared its tokens
        # (before the agent's link, on the same session) and the world would
        # have published /clock, /tf and the rest three times.
        def tick() -> int:
            for r in raw.session.get(f"swarm/{swarm.run}/world/state", timeout=2.0):
                if r.ok is not None:
                    return json.loads(r.ok.payload.to_bytes())["tick"]
            return -1
        wait_for("the world's third sample", lambda: tick() >= 3, timeout=60)
        assert [r for r in raw.session.liveliness().get(f"swarm/{swarm.run}/alive/**", timeout=2.0) if r.ok], \
            "the agents' tokens are on the router"
        assert raw.tokens() == []
        assert raw.samples == []
        assert swarm.wait(60) == 0, swarm.text()
    finally:
        swarm.stop()
        if raw is not None:
            raw.close()
