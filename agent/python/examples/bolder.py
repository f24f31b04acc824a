"""A controller of your own, in Python: the paper's exact law, but bolder when
nobody is near (twice the goal gain with no neighbour in range).

    python agent/python/examples/bolder.py --run demo --id 5

(the same flags as ``python -m scentswarm_agent``, without --controller).
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import threading

from scentswarm_agent import Measurement, Options, SpawnRecord, run


def bolder(record: SpawnRecord):
    """Called once with the spawn record; returns the function called on every Sense."""
    p = record.params

    def control(m: Measurement) -> tuple[float, float]:
        k = p.k_m_s if m.contact is not None else 2.0 * p.k_m_s
        vx, vy = k * math.cos(m.goal_bearing), k * math.sin(m.goal_bearing)
        if m.contact is not None:
            r, alpha = m.contact
            push = p.k_m_s * p.c2_m3 / r**3
            vx, vy = vx - push * math.cos(alpha), vy - push * math.sin(alpha)
        lever = p.wheel_base_m / (2.0 * p.a_m)  # P's velocity to wheel speeds (paper eq. 3.4)
        u1, u2 = vx - lever * vy, vx + lever * vy
        s = min(1.0, p.v_max_m_s / max(abs(u1), abs(u2), 1e-12))
        return u1 * s, u2 * s

    return control


if __name__ == "__main__":
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--run", default="demo")
    a.add_argument("--id", type=int, required=True)
    a.add_argument("--connect", default="tcp/127.0.0.1:7447")
    args = a.parse_args()
    logging.basicConfig(level=logging.INFO)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    run(bolder, Options(args.run, args.id, args.connect, implementation="python bolder.py 0.1.0"), stop)
