"""``python -m scentswarm_browser.picture OUT.png``: the README's picture of the
live view: the default `up` run (multi, fuzzy, realtime ×10), vehicle 5 cut
off by a partition at t ≈ 150 s and selected."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from .harness import Proc, binary, chromium, free_port, open_page, page_state, scentswarm, wait_for


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/view.png")
    with tempfile.TemporaryDirectory() as tmp, chromium() as browser:
        port = free_port()
        up = Proc([binary("scentswarm"), "up", "--port", str(port), "--rest", "none", "--view", "127.0.0.1:0",
                   "--run", "picture", "--out", str(Path(tmp) / "run")], Path(tmp), "up")
        try:
            page = open_page(browser, up.url(), 1400, 860)
            wait_for("t = 150 s", lambda: (page_state(page)["t"] or 0) >= 150, 60)
            r = scentswarm("fault", "add", "--kind", "partition", "--ids", "5", "--run", "picture",
                           "--connect", f"tcp/127.0.0.1:{port}")
            assert r.returncode == 0, r.stderr
            page.evaluate("scentswarm.select(5)")
            wait_for("vehicle 5 cut and its agent's state", lambda: "controller" in page.inner_text("#vehicle")
                     and any(v["id"] == 5 and v["state"] == "cut" for v in page_state(page)["vehicles"]), 10)
            wait_for("t = 175 s", lambda: page_state(page)["t"] >= 175, 20)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
            print(f"wrote {out}")
        finally:
            up.stop()


if __name__ == "__main__":
    main()
