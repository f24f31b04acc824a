"""Bad input to the viewer: one clear sentence, or a clear message on the page;
never a panic or a blank page."""

import os
import socket

from scentswarm_browser.harness import (
    Proc, binary, free_port, open_page, page_state, scentswarm, wait_for,
)


def one_sentence(r, *words):
    assert r.returncode != 0
    err = r.stderr.strip()
    assert "panicked" not in err and err.count("\n") == 0, err
    for w in words:
        assert w in err, err
    return err


def test_a_run_directory_that_does_not_exist(tmp_path):
    one_sentence(scentswarm("view", str(tmp_path / "nope"), "--http", "127.0.0.1:0"), "no such run directory")


def test_a_directory_without_a_trajectory(tmp_path):
    one_sentence(scentswarm("view", str(tmp_path), "--http", "127.0.0.1:0"), "no trajectory.csv", "not a run directory")
    (tmp_path / "trajectory.csv").write_text("t,id,x_c,y_c,theta,x_p,y_p,u1,u2,phi,range,alpha,sense_lost,cmd_lost\n")
    one_sentence(scentswarm("view", str(tmp_path), "--http", "127.0.0.1:0"), "no scenario.toml")


def test_an_address_in_use(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        one_sentence(scentswarm("view", "--http", f"127.0.0.1:{port}"), "already in use", "--http")
        one_sentence(scentswarm("up", "--view", f"127.0.0.1:{port}", "--port", str(free_port()),
                                "--out", str(tmp_path / "run")), "already in use", "--view")
    one_sentence(scentswarm("view", "--http", "localhost"), "expected HOST:PORT")


def test_a_router_that_cannot_be_reached():
    port = free_port()
    one_sentence(scentswarm("view", "--connect", f"tcp/127.0.0.1:{port}", "--http", "127.0.0.1:0"),
                 f"127.0.0.1:{port}")


def test_a_run_nobody_serves_then_starts(browser, tmp_path):
    port = free_port()
    connect = f"tcp/127.0.0.1:{port}"
    run = f"ghost-{os.getpid()}"
    procs = [Proc([binary("scentswarm"), "router", "--listen", connect], tmp_path, "router")]
    try:
        wait_for("the router", lambda: socket.create_connection(("127.0.0.1", port), 1).close() or True, 20)
        view = Proc([binary("scentswarm"), "view", "--run", run, "--connect", connect, "--http", "127.0.0.1:0"],
                    tmp_path, "view")
        procs.append(view)
        page = open_page(browser, view.url())
        wait_for("the page to say it waits", lambda: f"waiting for run {run}" in page.inner_text("#banner")
                 and page.is_visible("#banner"), 10)
        assert page_state(page)["status"] == "waiting"
        procs.append(Proc([binary("world"), "--run", run, "--connect", connect, "--scenario", "single",
                           "--clock", "realtime", "--speed", "4", "--out", str(tmp_path / "run")], tmp_path, "world"))
        procs.append(Proc([binary("agent"), "--run", run, "--id", "0", "--connect", connect], tmp_path, "agent"))
        wait_for("the page to recover", lambda: page_state(page)["status"] == "live"
                 and len(page_state(page)["vehicles"]) == 1 and not page.is_visible("#banner"), 30)
        assert not page.js_errors, page.js_errors
    finally:
        for p in reversed(procs):
            p.stop()
