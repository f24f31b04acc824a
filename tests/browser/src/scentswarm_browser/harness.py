"""Processes and pages for the view's tests and benchmarks.

Every process is started here, remembered by its PID, and ended by that PID.
Binaries come from ``$SCENTSWARM_BIN`` (default: ``target/release`` of the
repository this file is in).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import urllib.request
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from scentswarm_testkit import BIN, REPO, binary, free_port, wait_for  # noqa: F401 - re-exported

CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


class Proc:
    """A process of ours, its output in files under ``logs``."""

    def __init__(self, args: list[str], logs: Path, name: str, env: dict[str, str] | None = None):
        logs.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.out_path, self.err_path = logs / f"{name}.out", logs / f"{name}.err"
        self._out, self._err = open(self.out_path, "wb"), open(self.err_path, "wb")
        self.p = subprocess.Popen(args, stdout=self._out, stderr=self._err, env={**os.environ, **(env or {})})

    @property
    def pid(self) -> int:
        return self.p.pid

    def text(self) -> str:
        return self.out_path.read_text(errors="replace") + self.err_path.read_text(errors="replace")

    def url(self, timeout: float = 60.0) -> str:
        """The page address the process printed ("view: http://.../?token=..."), its token included."""

        def find() -> str | None:
            if self.p.poll() is not None:
                raise AssertionError(f"{self.name} exited with {self.p.returncode}:\n{self.text()}")
            m = re.search(r"view: (http://\S+/(?:\?token=[0-9A-Za-z_-]+)?)", self.text())
            return m.group(1) if m else None

        return wait_for(f"{self.name} to print its view address", find, timeout)

    def wait(self, timeout: float = 60.0) -> int:
        return self.p.wait(timeout)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> int | None:
        if self.p.poll() is None:
            self.p.send_signal(sig)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(5)
        self._out.close()
        self._err.close()
        return self.p.returncode


def scentswarm(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([binary("scentswarm"), *args], capture_output=True, text=True, timeout=timeout)


def get_json(url: str, timeout: float = 3.0) -> Any:
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return json.loads(r.read())


def rest_state(rest_port: int, run: str) -> dict[str, Any] | None:
    """``world/state`` through Zenoh's REST plugin (None when no world answers)."""
    replies = get_json(f"http://127.0.0.1:{rest_port}/swarm/{run}/world/state")
    return replies[0]["value"] if replies else None


def child_pid(parent: int, needle: str) -> int:
    """The PID of a child of ``parent`` (a process we started) whose command line holds ``needle``."""
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == parent and needle in cmd:
            return int(d.name)
    raise AssertionError(f"no child of {parent} runs '{needle}'")


@contextmanager
def chromium() -> Iterator[Any]:
    """Debian's chromium, headless, driven by Playwright. Fails when it cannot run."""
    from playwright.sync_api import sync_playwright

    exe = shutil.which("chromium")
    if exe is None:
        raise RuntimeError("chromium is not installed (apt-get install chromium): the view's tests need it")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, headless=True, args=CHROMIUM_FLAGS)
        try:
            yield browser
        finally:
            browser.close()


def open_page(browser: Any, url: str, width: int = 1400, height: int = 900) -> Any:
    page = browser.new_page(viewport={"width": width, "height": height})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.js_errors = errors
    page.goto(url)
    return page


def page_state(page: Any) -> dict[str, Any]:
    return page.evaluate(
        "() => ({run: scentswarm.run, mode: scentswarm.mode, t: scentswarm.t, tick: scentswarm.tick,"
        " status: scentswarm.status, operator: scentswarm.operator, faults: scentswarm.faults,"
        " vehicles: scentswarm.vehicles})"
    )


# Pixels: read back from the canvas in the page, so no image library is needed.
CANVAS_CHECK = """() => {
  const c = document.getElementById('arena');
  const ctx = c.getContext('2d');
  const dpr = window.devicePixelRatio || 1;
  const img = ctx.getImageData(0, 0, c.width, c.height).data;
  let differ = 0;
  for (let i = 0; i < img.length; i += 4) {
    if (img[i] < 245 || img[i + 1] < 245 || img[i + 2] < 245) differ++;
  }
  const hex = h => [1, 3, 5].map(k => parseInt(h.slice(k, k + 2), 16));
  const hits = scentswarm.vehicles.map(v => {
    const p = scentswarm.toScreen(v.x_c, v.y_c);
    const x = Math.round(p.x * dpr), y = Math.round(p.y * dpr);
    if (x < 0 || y < 0 || x >= c.width || y >= c.height) return {id: v.id, visible: false};
    const k = (y * c.width + x) * 4;
    const want = hex(scentswarm.colours[v.state]);
    const got = [img[k], img[k + 1], img[k + 2]];
    return {id: v.id, state: v.state, visible: true, got, want,
            match: got.every((g, j) => Math.abs(g - want[j]) <= 12)};
  });
  return {pixels: c.width * c.height, differ, hits};
}"""


def check_pixels(page: Any, shot: Path) -> dict[str, Any]:
    """Saves a screenshot and checks the canvas is drawn: enough pixels differ
    from the background, and each visible vehicle's state colour is where the
    page says the vehicle is (all but a few, where two bodies overlap)."""
    shot.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(shot))
    r = page.evaluate(CANVAS_CHECK)
    assert r["differ"] > 0.01 * r["pixels"], f"the canvas is nearly blank: {r['differ']} of {r['pixels']} pixels drawn"
    visible = [h for h in r["hits"] if h["visible"]]
    assert visible, "no vehicle is inside the canvas"
    wrong = [h for h in visible if not h["match"]]
    assert len(wrong) <= max(1, len(visible) // 10), f"vehicles not drawn in their colour where the page says they are: {wrong[:5]}"
    return r


def screenshots_dir() -> Path:
    return Path(os.environ.get("SCENTSWARM_SCREENSHOTS", REPO / "target" / "screenshots"))
