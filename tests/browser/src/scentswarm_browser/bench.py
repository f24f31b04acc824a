"""``scentswarm-view-bench``: the web view's speed in headless Chromium.

Prints, for 500 vehicles live (a ``scentswarm up`` run) and in replay (a
``scentswarm sim`` run directory played at ×10 and at ×100), the page's frames
per second (``requestAnimationFrame`` callbacks, counted over 5 s), how many of
them drew the arena (the page draws only when a sample, the view or the
selection changed: at ×100 every callback has a new sample), and the mean time
of one draw; and how long a 100-vehicle, 10 000-sample run takes to open (the
viewer's loading, then the page's first drawn sample). Figures only: the
targets are printed beside them, nothing is asserted.
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path

from .harness import Proc, binary, chromium, free_port, open_page, page_state, scentswarm, wait_for


COUNTERS = "[scentswarm.rafs, scentswarm.draws, scentswarm.draw_ms_total, scentswarm.frames_received, scentswarm.tick || 0]"


def drawing_rate(page, seconds: float) -> str:
    """The page's rates over ``seconds``, as one line."""
    r0, d0, m0, k0, t0 = page.evaluate(COUNTERS)
    start = time.monotonic()
    time.sleep(seconds)
    r1, d1, m1, k1, t1 = page.evaluate(COUNTERS)
    dt = time.monotonic() - start
    samples = (k1 - k0) if k1 > k0 else (t1 - t0)
    ms = (m1 - m0) / max(1, d1 - d0)
    return (f"{(r1 - r0) / dt:.1f} frames/s (target ≥ 30), {(d1 - d0) / dt:.1f} of them drew, "
            f"{ms:.2f} ms per draw (≈ {1000 / max(ms, 1e-3):.0f} draws/s possible), {samples / dt:.1f} samples/s")


def replay_fps(browser, work: Path, n: int, seconds: float) -> str:
    run = work / f"replay{n}"
    r = scentswarm("sim", "--scenario", "random", "--agents", str(n), "--duration", "300", "--out", str(run),
                   timeout=600)
    assert r.returncode == 0, r.stderr
    view = Proc([binary("scentswarm"), "view", str(run), "--http", "127.0.0.1:0"], work, f"view-replay{n}")
    try:
        page = open_page(browser, view.url())
        wait_for("the replay", lambda: page_state(page)["t"] is not None, 30)
        lines = []
        for speed in ("10", "100"):
            page.evaluate("scentswarm.seek(0)")
            page.select_option("#speed", speed)
            page.click("#play")
            lines.append(f"replay, {n} vehicles, playing ×{speed}: " + drawing_rate(page, seconds))
            page.click("#play")
        return "\n  ".join(lines)
    finally:
        view.stop()


def live_fps(browser, work: Path, n: int, seconds: float) -> str:
    port = free_port()
    up = Proc([binary("scentswarm"), "up", "--scenario", "random", "--agents", str(n), "--clock", "realtime",
               "--speed", "10", "--duration", "3000", "--port", str(port), "--rest", "none",
               "--view", "127.0.0.1:0", "--run", "viewbench", "--out", str(work / f"live{n}")], work, f"up{n}")
    try:
        page = open_page(browser, up.url())
        wait_for(f"{n} vehicles on the page, all running",
                 lambda: len(s := page_state(page)["vehicles"]) == n and all(v["state"] == "running" for v in s),
                 300, 0.5)
        return f"live, {n} vehicles, realtime ×10 (the agents share the machine): " + drawing_rate(page, seconds)
    finally:
        up.stop(timeout=60)


def replay_open(browser, work: Path, n: int, samples: int) -> str:
    run = work / f"open{n}"
    r = scentswarm("sim", "--scenario", "random", "--agents", str(n), "--duration", str(samples - 1),
                   "--out", str(run), timeout=1200)
    assert r.returncode == 0, r.stderr
    t0 = time.monotonic()
    view = Proc([binary("scentswarm"), "view", str(run), "--http", "127.0.0.1:0"], work, f"view-open{n}")
    try:
        url = view.url(120)
        served = time.monotonic() - t0
        loaded = re.search(r"loaded in ([0-9.]+) s", view.text())
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        t1 = time.monotonic()
        page.goto(url)
        wait_for("the first sample drawn", lambda: page.evaluate("scentswarm.t !== null && scentswarm.draws > 0"), 60, 0.01)
        opened = time.monotonic() - t1
        return (f"replay of {n} vehicles × {samples} samples: the viewer loads it in "
                f"{loaded.group(1) if loaded else '?'} s (serving after {served:.2f} s), "
                f"the page shows its first sample {opened:.2f} s after opening (target < 2 s)")
    finally:
        view.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=500, help="vehicles of the drawing benchmarks (500)")
    ap.add_argument("--seconds", type=float, default=5.0, help="seconds each rate is counted over (5)")
    ap.add_argument("--skip-live", action="store_true", help="leave out the live run (it starts N agent processes)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, chromium() as browser:
        work = Path(tmp)
        print("scentswarm view in headless Chromium")
        print("  " + replay_fps(browser, work, a.vehicles, a.seconds), flush=True)
        if not a.skip_live:
            print("  " + live_fps(browser, work, a.vehicles, a.seconds), flush=True)
        print("  " + replay_open(browser, work, 100, 10_000), flush=True)


if __name__ == "__main__":
    main()
