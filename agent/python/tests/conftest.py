"""Our binaries and free ports come from ``scentswarm_testkit`` (``./tests/testkit``);
the repository is the one this file is in."""

from __future__ import annotations

from pathlib import Path

from scentswarm_testkit import binary, free_port  # noqa: F401 - used by the tests

REPO = Path(__file__).resolve().parents[3]
