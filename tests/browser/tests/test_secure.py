"""The view of a secure run: the operator's page changes faults, the
observer's has no buttons and its requests change nothing."""

import os
import re

import pytest

from scentswarm_browser.harness import (
    Proc, binary, free_port, open_page, page_state, scentswarm, wait_for,
)


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    d = tmp_path_factory.mktemp("secure")
    port = free_port()
    run = f"view-secure-{os.getpid()}"
    out = d / "run"
    up = Proc([binary("scentswarm"), "up", "--secure", "--run", run, "--port", str(port), "--rest", "none",
               "--view", "127.0.0.1:0", "--speed", "2", "--duration", "900", "--out", str(out)], d, "up")
    url = up.url()
    look = wait_for("the look-only address", lambda: (m := re.search(r"look only: (http://\S+/\?token=[0-9a-f]+)", up.text())) and m.group(1), 10)
    connect = f"tcp/127.0.0.1:{port}"
    observer = Proc([binary("scentswarm"), "view", "--run", run, "--connect", connect, "--zenoh-config",
                     str(out / "secure" / "observer.json5"), "--http", "127.0.0.1:0"], d, "observer-view")
    yield {"url": url, "look": look, "observer": observer.url(), "run": run, "connect": connect,
           "operator": str(out / "secure" / "operator.json5")}
    observer.stop()
    up.stop()


def fault_list(s):
    r = scentswarm("fault", "list", "--run", s["run"], "--connect", s["connect"], "--zenoh-config", s["operator"])
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_the_observer_sees_the_swarm_and_cannot_change_faults(browser, secure):
    page = open_page(browser, secure["observer"])
    wait_for("ten vehicles through the access rules", lambda: len(page_state(page)["vehicles"]) == 10, 30)
    assert page.evaluate("scentswarm.operator") is False
    assert not page.is_visible("#loss") and not page.is_visible("#clear")
    assert not page.js_errors, page.js_errors
    # The request a button would make, made by hand: refused, and nothing changes.
    status = page.evaluate("""() => fetch('/api/faults', {method: 'POST', headers: {'content-type': 'application/json'},
        body: JSON.stringify({action: 'add', kind: 'partition', ids: [1]})}).then(r => r.status)""")
    assert status == 403
    assert "no faults" in fault_list(secure)


def test_the_operators_page_adds_a_fault(browser, secure):
    page = open_page(browser, secure["url"])
    wait_for("ten vehicles", lambda: len(page_state(page)["vehicles"]) == 10, 30)
    assert page.evaluate("scentswarm.operator") is True
    page.click("#loss")
    wait_for("the loss fault in `scentswarm fault list`", lambda: '"loss"' in fault_list(secure), 10)
    assert not page.js_errors, page.js_errors


def test_the_look_only_token_of_the_operators_view_sees_but_cannot_change(browser, secure):
    page = open_page(browser, secure["look"])
    wait_for("ten vehicles", lambda: len(page_state(page)["vehicles"]) == 10, 30)
    assert page.evaluate("scentswarm.operator") is False
    assert not page.is_visible("#loss")
    assert not page.js_errors, page.js_errors
    answer = page.evaluate("""() => fetch('/api/faults', {method: 'POST', headers: {'content-type': 'application/json'},
        body: JSON.stringify({action: 'add', kind: 'partition', ids: [1]})}).then(async r => [r.status, await r.text()])""")
    assert answer[0] == 403 and "look" in answer[1], answer
    assert '"partition"' not in fault_list(secure)
