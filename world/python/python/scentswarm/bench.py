"""``python -m scentswarm.bench``: what the Python API costs, in one run.

1. A built-in-controller run from Python (``sim(..., record=False)``) against
   the same run driven from Rust alone in this process (what ``scentswarm sim``
   does, less the records): the ratio is the API's own cost.
2. A controller written in Python: the cost per call per vehicle-sample beyond
   the controller's own Python time (that time measured by calling it in a
   plain Python loop on the same kind of measurements).
3. The same model as a plain NumPy loop (vectorised over the vehicles; the
   nearest neighbour by a distance matrix), the way a Python simulator of it
   is usually written: vehicle-samples per second beside ours.

Each figure is the median of ``--rounds`` rounds, the cases taking turns.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

import scentswarm as ss


def exact_law(record: ss.SpawnRecord):
    """The exact controller in Python (paper eqs. 3.4, 3.5, saturation)."""
    p = record.params
    k, c2, lever, vmax = p.k_m_s, p.c2_m3, p.wheel_base_m / (2.0 * p.a_m), p.v_max_m_s
    cos, sin = math.cos, math.sin

    def control(m: ss.Measurement) -> tuple[float, float]:
        phi = m.goal_bearing
        vx, vy = k * cos(phi), k * sin(phi)
        c = m.contact
        if c is not None:
            r, alpha = c
            push = k * c2 / (r * r * r)
            vx, vy = vx - push * cos(alpha), vy - push * sin(alpha)
        u1, u2 = vx - lever * vy, vx + lever * vy
        peak = max(abs(u1), abs(u2))
        if peak > vmax:
            u1, u2 = u1 * (vmax / peak), u2 * (vmax / peak)
        return u1, u2

    return control


def numpy_model(n: int, samples: int, seed: int) -> float:
    """Seconds for ``samples`` samples of ``n`` vehicles of the same model in NumPy."""
    rng = np.random.default_rng(seed)
    a, wheel, k, c2, vmax, sensing = 0.58, 0.58, 0.1136, 10.0, 0.45, 10.0
    side = 2.0 * math.sqrt(n) * 2.0
    x, y = rng.uniform(-side, side, n), rng.uniform(-side, side, n)
    th = rng.uniform(-math.pi, math.pi, n)
    gx = gy = 0.0
    lever = wheel / (2.0 * a)
    start = time.perf_counter()
    for _ in range(samples):
        px, py = x + a * np.cos(th), y + a * np.sin(th)
        phi = np.arctan2(gy - py, gx - px) - th + rng.uniform(-math.pi / 2, math.pi / 2, n)
        dx, dy = px[None, :] - px[:, None], py[None, :] - py[:, None]
        d = np.hypot(dx, dy)
        np.fill_diagonal(d, np.inf)
        j = d.argmin(axis=1)
        rows = np.arange(n)
        r = d[rows, j]
        seen = r < sensing
        rm = np.maximum(r + rng.uniform(-0.4, 0.4, n), 1e-3)
        alpha = np.arctan2(dy[rows, j], dx[rows, j]) - th + rng.uniform(-math.pi / 20, math.pi / 20, n)
        push = np.where(seen, k * c2 / rm**3, 0.0)
        vx = k * np.cos(phi) - push * np.cos(alpha)
        vy = k * np.sin(phi) - push * np.sin(alpha)
        u1, u2 = vx - lever * vy, vx + lever * vy
        peak = np.maximum(np.maximum(np.abs(u1), np.abs(u2)), 1e-12)
        s = np.minimum(1.0, vmax / peak)
        u1, u2 = u1 * s, u2 * s
        v, w = 0.5 * (u1 + u2), (u2 - u1) / wheel
        turning = np.abs(w) > 1e-9
        ws = np.where(turning, w, 1.0)
        nth = th + w
        x = np.where(turning, x + v / ws * (np.sin(nth) - np.sin(th)), x + v * np.cos(th))
        y = np.where(turning, y - v / ws * (np.cos(nth) - np.cos(th)), y + v * np.sin(th))
        th = nth
    return time.perf_counter() - start


def own_time(factory, s: ss.Scenario, calls: int) -> float:
    """Seconds per call of the control function alone, in a Python loop."""
    rng = np.random.default_rng(1)
    ms = [ss.Measurement(float(g), (float(r), float(b)) if r < 10 else None)
          for g, r, b in zip(rng.uniform(0, 2 * math.pi, 4096), rng.uniform(1, 14, 4096),
                             rng.uniform(0, 2 * math.pi, 4096))]
    control = factory(ss.SpawnRecord.from_json(s.spawn_record(s.ids[0])))
    start = time.perf_counter()
    done = 0
    while done < calls:
        for m in ms:
            control(m)
        done += len(ms)
    return (time.perf_counter() - start) / done


def main() -> None:
    a = argparse.ArgumentParser(prog="python -m scentswarm.bench", description=__doc__.splitlines()[0])
    a.add_argument("--agents", type=int, default=1000)
    a.add_argument("--samples", type=int, default=600)
    a.add_argument("--rounds", type=int, default=5)
    a.add_argument("--threads", type=int, default=None)
    args = a.parse_args()
    s = ss.Scenario.builtin("random", controller="exact", agents=args.agents, duration=float(args.samples), seed=1)
    work = args.agents * (args.samples + 1)
    print(f"scentswarm {ss.__version__}: random scenario, {args.agents} vehicles, {args.samples} samples, "
          f"exact controller, paper noise; medians of {args.rounds} rounds, the cases taking turns")
    cases = {
        "rust": lambda: ss._native.time_rust(s, threads=args.threads),
        "python": lambda: timed(lambda: ss.sim(s, threads=args.threads, record=False)),
        "python, arrays kept": lambda: timed(lambda: ss.sim(s, threads=args.threads)),
        "python controller": lambda: timed(lambda: ss.sim(s, threads=args.threads, record=False,
                                                           controllers=exact_law)),
        "numpy loop": lambda: numpy_model(args.agents, args.samples, 1),
    }
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.rounds):
        for name, f in cases.items():
            times[name].append(f())
    med = {k: statistics.median(v) for k, v in times.items()}
    own = own_time(exact_law, s, 200_000)
    print(f"\n  {'':34} {'s':>8} {'vehicle-samples/s':>18} {'÷ rust':>8}")
    for name, t in med.items():
        print(f"  {name:34} {t:8.3f} {work / t:18,.0f} {t / med['rust']:8.3f}")
    api = med["python"] / med["rust"] - 1.0
    per_call = (med["python controller"] - med["python"]) / work
    print(f"\n  the Python API's own cost on a built-in run: {100 * api:+.1f}% (target: within 5%)")
    print(f"  a Python controller: {1e6 * per_call:.2f} µs per vehicle-sample in all, of which the "
          f"controller's own Python time {1e6 * own:.2f} µs;")
    print(f"    beyond it: {1e6 * (per_call - own):.2f} µs per call (target: at most 2 µs)")
    print(f"  the NumPy loop of the same model: {med['numpy loop'] / med['rust']:.1f}× our built-in run's time, "
          f"{med['numpy loop'] / med['python controller']:.2f}× our run with the controller in Python")


def timed(f) -> float:
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
