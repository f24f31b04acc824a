"""The live view of a `scentswarm up` run: positions, a killed agent, a
partition, the operator's buttons, pixels."""

import math
import os
import signal

import pytest

from scentswarm_browser.harness import (
    Proc, binary, check_pixels, child_pid, free_port, open_page, page_state, rest_state,
    scentswarm, screenshots_dir, wait_for,
)

SPEED = 2.0  # samples per wall second (T = 1 s)


@pytest.fixture(scope="module")
def swarm(tmp_path_factory):
    d = tmp_path_factory.mktemp("live")
    port, rest = free_port(), free_port()
    run = f"view-live-{os.getpid()}"
    up = Proc([binary("scentswarm"), "up", "--run", run, "--port", str(port), "--rest", f"127.0.0.1:{rest}",
               "--view", "127.0.0.1:0", "--speed", str(SPEED), "--restart", "never", "--duration", "900",
               "--out", str(d / "run")], d, "up")
    url = up.url()
    wait_for("all ten agents", lambda: (st := rest_state(rest, run)) and st["agents_alive"] == 10 and st["tick"] > 2, 60)
    yield {"up": up, "url": url, "run": run, "rest": rest, "connect": f"tcp/127.0.0.1:{port}"}
    up.stop()


@pytest.fixture(scope="module")
def page(browser, swarm):
    p = open_page(browser, swarm["url"])
    wait_for("the first frame", lambda: page_state(p)["tick"] is not None, 20)
    yield p
    assert not p.js_errors, p.js_errors


def vehicle(page, i):
    return next(v for v in page_state(page)["vehicles"] if v["id"] == i)


def fault_list(swarm):
    r = scentswarm("fault", "list", "--run", swarm["run"], "--connect", swarm["connect"])
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_every_vehicle_is_where_the_world_says(page, swarm):
    assert page.evaluate("scentswarm.mode") == "live"
    assert page.evaluate("scentswarm.run") == swarm["run"]

    # world/state is the world after its latest step; the frame of that tick
    # reaches the page a moment later. Hold the state and wait for the page.
    def same_tick():
        st = rest_state(swarm["rest"], swarm["run"])
        if st is None:
            return None
        s = wait_for("the page to reach the state's tick", lambda: (x := page_state(page))["tick"] >= st["tick"] and x, 5, 0.01)
        if s["tick"] != st["tick"]:
            return None
        truth = {v["id"]: v for v in st["vehicles"]}
        assert sorted(v["id"] for v in s["vehicles"]) == sorted(truth) and len(truth) == 10
        return (max(math.hypot(v["x_c"] - truth[v["id"]]["x_c"], v["y_c"] - truth[v["id"]]["y_c"])
                    for v in s["vehicles"]),)

    (worst,) = wait_for("the page and world/state at the same tick", same_tick, 30, 0.05)
    assert worst <= 0.05, worst
    assert all(v["state"] == "running" for v in page_state(page)["vehicles"])
    check_pixels(page, screenshots_dir() / "view-live.png")


def test_the_operators_button_adds_a_fault(page, swarm):
    assert page.evaluate("scentswarm.operator") is True
    assert page.is_visible("#loss")
    page.fill("#loss-p", "0.2")
    page.click("#loss")
    wait_for("the loss fault in `scentswarm fault list`", lambda: '"loss"' in fault_list(swarm), 10)
    wait_for("the page to list it", lambda: any(f["kind"] == "loss" for f in page_state(page)["faults"]), 5)
    page.click("#clear")
    wait_for("the faults cleared", lambda: "no faults" in fault_list(swarm), 10)


def test_a_partition_shows_the_vehicle_cut(page, swarm):
    r = scentswarm("fault", "add", "--kind", "partition", "--ids", "5", "--run", swarm["run"],
                   "--connect", swarm["connect"])
    assert r.returncode == 0, r.stderr
    wait_for("vehicle 5 cut", lambda: vehicle(page, 5)["state"] == "cut", 5)
    wait_for("the page to list the partition in force",
             lambda: any(f["kind"] == "partition" and f.get("ids") == [5] and f["active"]
                         for f in page_state(page)["faults"]), 3)
    page.evaluate("scentswarm.select(5)")
    wait_for("the agent's state in the panel", lambda: "controller" in page.inner_text("#vehicle"), 5)
    check_pixels(page, screenshots_dir() / "view-live-partition.png")
    scentswarm("fault", "clear", "--run", swarm["run"], "--connect", swarm["connect"])


def test_a_killed_agent_shows_gone_or_stale(page, swarm):
    st = rest_state(swarm["rest"], swarm["run"])
    timeout_s = st["scene"]["cmd_timeout_samples"] * st["scene"]["sample_period_s"] / SPEED
    pid = child_pid(swarm["up"].pid, "--id 3 ")
    os.kill(pid, signal.SIGKILL)
    wait_for("vehicle 3 gone or stale", lambda: vehicle(page, 3)["state"] in ("gone", "stale"), timeout_s + 2)
    assert vehicle(page, 4)["state"] == "running"
