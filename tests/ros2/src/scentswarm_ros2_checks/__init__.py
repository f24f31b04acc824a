"""What the ROS 2 checks share: ROS 2 Jazzy's type hashes, a rosbags type
store with our Sense, the `.msg` files zenoh-ros2-sdk reads (it fetches them
from GitHub otherwise, which this machine cannot reach), a `scentswarm up` run,
and trajectory.csv."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scentswarm_testkit import REPO, binary, free_port

SENSE = "scentswarm_msgs/msg/Sense"
SENSE_MSG = REPO / "deploy" / "ros2" / "scentswarm_msgs" / "msg" / "Sense.msg"

# ROS 2 Jazzy's own RIHS01 hashes, as its packages install them
# (share/<package>/msg/<Name>.json, "type_hashes"), for the standard types we
# publish. PointStamped's is not among the files at hand; it is checked
# against rosbags and zenoh-ros2-sdk, which compute it each their own way.
JAZZY_HASHES = {
    "tf2_msgs/msg/TFMessage": "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "nav_msgs/msg/Odometry": "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    "rosgraph_msgs/msg/Clock": "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    "geometry_msgs/msg/Twist": "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
}
STANDARD = [*JAZZY_HASHES, "geometry_msgs/msg/PointStamped"]


def typestore():
    """rosbags' ROS 2 Jazzy type store, with our Sense read from its .msg file."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(SENSE_MSG.read_text(), SENSE))
    return store


def ros_type_of_dds(dds: str) -> str:
    """`nav_msgs::msg::dds_::Odometry_` → `nav_msgs/msg/Odometry`."""
    pkg, kind, _, leaf = dds.split("::")
    return f"{pkg}/{kind}/{leaf.rstrip('_')}"


def write_msgdir(root: Path) -> Path:
    """The .msg file of every type we speak and every type they use, in
    zenoh-ros2-sdk's layout (ROOT/pkg/msg/Name.msg): the standard ones as
    rosbags' Jazzy store defines them, ours from the repository."""
    store = get_typestore(Stores.ROS2_JAZZY)
    todo, done = list(STANDARD), set()
    while todo:
        name = todo.pop()
        if name in done:
            continue
        done.add(name)
        text, _ = store.generate_msgdef(name, ros_version=2)
        own = text.split("=" * 80)[0]
        pkg, _, leaf = name.split("/")
        path = root / pkg / "msg" / f"{leaf}.msg"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(own)
        for part in text.split("=" * 80)[1:]:
            dep = part.strip().splitlines()[0].removeprefix("MSG: ")
            p, leaf2 = dep.split("/")
            todo.append(f"{p}/msg/{leaf2}")
    ours = root / "scentswarm_msgs" / "msg" / "Sense.msg"
    ours.parent.mkdir(parents=True, exist_ok=True)
    ours.write_text(SENSE_MSG.read_text())
    return root


def sdk(port: int, msgdir: Path):
    """zenoh-ros2-sdk on the router at `port`, reading .msg files from `msgdir`
    (its session and registry are process-wide singletons: both start afresh)."""
    import zenoh_ros2_sdk
    from zenoh_ros2_sdk import message_registry, session

    old = session.ZenohSession._instance
    if old is not None:
        old.session.close()
    session.ZenohSession._instance = None
    message_registry._registry = None
    zenoh_ros2_sdk.get_registry(str(msgdir))
    session.ZenohSession.get_instance("127.0.0.1", port)
    return zenoh_ros2_sdk


class Swarm:
    """`scentswarm up` on a port of its own; stopped as Ctrl-C stops it."""

    def __init__(self, tmp: Path, flags: list[str], name: str = "ros"):
        self.port = free_port()
        self.run = f"{name}{os.getpid()}p{self.port}"
        self.out = tmp / "run"
        self.log_path = tmp / "up.log"
        self.up = subprocess.Popen(
            [binary("scentswarm"), "up", *flags, "--run", self.run, "--port", str(self.port), "--rest", "none",
             "--view", "none", "--out", str(self.out)],
            stdout=subprocess.DEVNULL, stderr=open(self.log_path, "w"))

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def wait(self, timeout: float) -> int:
        try:
            return self.up.wait(timeout)
        finally:
            self.stop()

    def stop(self) -> None:
        if self.up.poll() is None:
            os.kill(self.up.pid, signal.SIGINT)
            try:
                self.up.wait(30)
            except subprocess.TimeoutExpired:
                self.up.kill()
                self.up.wait()

    def text(self) -> str:
        return self.log_path.read_text()


def trajectory(out: Path) -> list[dict[str, str]]:
    with open(out / "trajectory.csv", newline="") as f:
        return list(csv.DictReader(f))


def by_id(rows: list[dict[str, str]], vehicle: int) -> list[dict[str, str]]:
    return [r for r in rows if int(r["id"]) == vehicle]


class Driver:
    """The ROS 2 controller of vehicle 4 (`scentswarm_ros2_checks.driver`), a
    process of its own; `env` adds to its environment."""

    def __init__(self, tmp: Path, port: int, msgdir: Path, name: str = "driver", env: dict | None = None):
        self.log = tmp / f"{name}.log"
        self.p = subprocess.Popen(
            [sys.executable, "-m", "scentswarm_ros2_checks.driver", "--port", str(port), "--id", "4",
             "--msgdir", str(msgdir)], stdout=open(self.log, "w"), stderr=subprocess.STDOUT,
            env={**os.environ, **(env or {})})

    def answered(self) -> int:
        return sum(1 for line in self.log.read_text().splitlines() if line.startswith("sense "))

    def kill(self) -> None:
        if self.p.poll() is None:
            os.kill(self.p.pid, signal.SIGKILL)
            self.p.wait()

    def stop(self) -> None:
        """SIGTERM; SIGKILL if it has not ended 10 s later (its Zenoh session
        may wait for a router that is gone)."""
        if self.p.poll() is None:
            os.kill(self.p.pid, signal.SIGTERM)
            try:
                self.p.wait(10)
            except subprocess.TimeoutExpired:
                self.kill()
