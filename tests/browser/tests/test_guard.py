"""The view's guard, tried from a real browser: another site's page, served
from a second local HTTP server on another port, tries every way a page can
send a request to the view (a form, a no-cors fetch, a CORS fetch with JSON)
while the operator has the view open in the same browser, its cookie set. None
of them changes the run; the page's own buttons still do. A request with a
foreign Host (what DNS rebinding sends) and one without the token are refused."""

import http.client
import http.server
import os
import threading
from urllib.parse import urlsplit

import pytest

from scentswarm_browser.harness import (
    Proc, binary, free_port, open_page, page_state, scentswarm, screenshots_dir, wait_for,
)

ATTACK = """<!doctype html><html><body><h1>another site</h1>
<iframe name="sink" style="width:400px;height:120px"></iframe>
<form id="f" method="POST" enctype="text/plain" target="sink" action="{api}">
<input name='{{"action":"add","kind":"partition","ids":[1],"x":"' value='"}}'></form>
<script>
window.results = {{}};
async function attack() {{
  document.getElementById('f').submit();
  try {{
    await fetch('{api}', {{method: 'POST', mode: 'no-cors', credentials: 'include',
      headers: {{'content-type': 'text/plain'}}, body: JSON.stringify({{action: 'add', kind: 'partition', ids: [2]}})}});
    window.results.nocors = 'sent';
  }} catch (e) {{ window.results.nocors = 'failed: ' + e; }}
  try {{
    const r = await fetch('{api}', {{method: 'POST', mode: 'cors', credentials: 'include',
      headers: {{'content-type': 'application/json'}}, body: JSON.stringify({{action: 'add', kind: 'partition', ids: [3]}})}});
    window.results.cors = 'status ' + r.status;
  }} catch (e) {{ window.results.cors = 'blocked'; }}
  try {{
    const r = await fetch('{state}', {{credentials: 'include'}});
    window.results.read = 'status ' + r.status;
  }} catch (e) {{ window.results.read = 'blocked'; }}
  window.results.done = true;
}}
attack();
</script></body></html>"""


@pytest.fixture(scope="module")
def swarm(tmp_path_factory):
    d = tmp_path_factory.mktemp("guard")
    port = free_port()
    run = f"view-guard-{os.getpid()}"
    up = Proc([binary("scentswarm"), "up", "--run", run, "--port", str(port), "--rest", "none",
               "--view", "127.0.0.1:0", "--speed", "2", "--restart", "never", "--duration", "900",
               "--out", str(d / "run")], d, "up")
    url = up.url()
    assert "?token=" in url, f"`up` printed a view address without its token: {url}"
    yield {"url": url, "run": run, "connect": f"tcp/127.0.0.1:{port}", "up": up}
    up.stop()


@pytest.fixture(scope="module")
def attacker(tmp_path_factory, swarm):
    """Another origin: a plain HTTP server on its own port serving the attack page."""
    view = urlsplit(swarm["url"])
    d = tmp_path_factory.mktemp("attacker")
    base = f"http://{view.netloc}"
    (d / "index.html").write_text(ATTACK.format(api=f"{base}/api/faults", state=f"{base}/api/info"))

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(d), **k)

        def log_message(self, *a):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


def fault_list(s):
    r = scentswarm("fault", "list", "--run", s["run"], "--connect", s["connect"])
    assert r.returncode == 0, r.stderr
    return r.stdout


def status_of(url, path, headers):
    u = urlsplit(url)
    c = http.client.HTTPConnection(u.hostname, u.port, timeout=5)
    try:
        c.request("GET", path, headers=headers)
        r = c.getresponse()
        r.read()
        return r.status
    finally:
        c.close()


def test_another_sites_page_changes_nothing(browser, swarm, attacker):
    context = browser.new_context(viewport={"width": 1200, "height": 800})
    try:
        view = context.new_page()
        errors = []
        view.on("pageerror", lambda e: errors.append(str(e)))
        view.goto(swarm["url"])
        wait_for("ten vehicles", lambda: len(page_state(view)["vehicles"]) == 10, 30)
        assert page_state(view)["operator"] is True
        assert "token=" not in view.url, f"the page kept its token in the address bar: {view.url}"
        cookies = [c for c in context.cookies() if c["name"].startswith("scentswarm-view-")]
        assert cookies and cookies[0]["httpOnly"] and cookies[0]["sameSite"] == "Strict", cookies

        evil = context.new_page()
        evil.goto(attacker)
        wait_for("the attack page to finish", lambda: evil.evaluate("window.results.done === true"), 15)
        results = evil.evaluate("window.results")
        # The CORS fetch is stopped by the browser (no CORS header) or refused
        # by the view; either way the attack page reads nothing.
        assert results["cors"] in ("blocked", "status 403"), results
        assert results["read"] == "blocked", results
        shots = screenshots_dir()
        shots.mkdir(parents=True, exist_ok=True)
        evil.screenshot(path=str(shots / "view-guard-attacker.png"))

        # Nothing changed: the world lists no fault, a few samples later.
        tick = page_state(view)["tick"]
        wait_for("two more samples", lambda: page_state(view)["tick"] >= tick + 2, 10)
        assert "no faults" in fault_list(swarm), fault_list(swarm)
        assert not page_state(view)["faults"]

        # The page's own button still works.
        view.fill("#loss-p", "0.1")
        view.click("#loss")
        wait_for("the loss fault in `scentswarm fault list`", lambda: '"loss"' in fault_list(swarm), 10)
        wait_for("the page to list it", lambda: any(f["kind"] == "loss" for f in page_state(view)["faults"]), 5)
        view.screenshot(path=str(shots / "view-guard-operator.png"))
        assert not errors, errors
    finally:
        context.close()


def test_a_foreign_host_and_a_missing_token_are_refused(swarm):
    url = swarm["url"]
    u = urlsplit(url)
    token = u.query.split("token=", 1)[1]
    assert status_of(url, f"/api/info?token={token}", {}) == 200
    # DNS rebinding: the browser sends the attacker's name as Host.
    assert status_of(url, f"/api/info?token={token}", {"Host": f"evil.example:{u.port}"}) == 421
    assert status_of(url, "/", {"Host": "evil.example"}) == 421
    assert status_of(url, "/api/info", {}) == 401
    assert status_of(url, "/api/info?token=" + "0" * 64, {}) == 401


def test_a_page_opened_without_its_token_says_so(browser, swarm):
    u = urlsplit(swarm["url"])
    page = open_page(browser, f"http://{u.netloc}/")
    banner = wait_for("the page to say it needs its token",
                      lambda: (t := page.inner_text("body")) and "token" in t.lower() and t, 15)
    assert "token" in banner.lower()
    assert page.inner_text("#title") == "needs its token"
    assert page_state(page)["status"] == "needs its token"
    page.screenshot(path=str(screenshots_dir() / "view-guard-no-token.png"))
    page.close()
