"""A ROS 2-style controller written with zenoh-ros2-sdk, not with our code's
network side: it subscribes to /vehicle_{id}/sense (scentswarm_msgs/msg/Sense),
computes the paper's exact law (the Python agent's, for the vehicle's default
parameters) and publishes the command on /vehicle_{id}/cmd_vel
(geometry_msgs/msg/Twist). It prints `sense TICK` for each Sense it answered.

    python -m scentswarm_ros2_checks.driver --port 7447 --id 4 --msgdir DIR
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from scentswarm_agent.controllers import Exact, Params

from . import sdk


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--id", type=int, required=True)
    ap.add_argument("--msgdir", type=Path, required=True)
    ap.add_argument("--domain", type=int, default=0)
    a = ap.parse_args(argv)

    ros = sdk(a.port, a.msgdir)
    params = Params()
    law = Exact(params)
    Vector3 = ros.get_message_class("geometry_msgs/msg/Vector3")
    out: list = []

    def on_sense(m) -> None:
        contact = (m.neighbour_range, m.neighbour_bearing) if m.neighbour_seen else None
        u1, u2 = law.command(m.goal_bearing, contact)
        v, omega = 0.5 * (u1 + u2), (u2 - u1) / params.wheel_base_m
        out[0].publish(linear=Vector3(x=v, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=omega))
        print(f"sense {m.tick}", flush=True)

    # The subscription first: the vehicle's agent waits for this publisher
    # before it joins the run, and by then the router knows the subscription.
    ros.ROS2Subscriber(topic=f"/vehicle_{a.id}/sense", msg_type="scentswarm_msgs/msg/Sense", callback=on_sense,
                       node_name=f"driver_{a.id}", domain_id=a.domain, router_port=a.port)
    out.append(ros.ROS2Publisher(topic=f"/vehicle_{a.id}/cmd_vel", msg_type="geometry_msgs/msg/Twist",
                                 node_name=f"driver_{a.id}", domain_id=a.domain, router_port=a.port))
    print("ready", flush=True)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    done.wait()
    # Straight out: the SDK's session may wait at exit for a router that the
    # run has already taken down.
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    sys.exit(main())
