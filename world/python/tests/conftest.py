"""Our binaries and free ports come from ``scentswarm_testkit`` (``./tests/testkit``);
the repository is the one this file is in. Every comparison with the command
line runs the binaries `cargo build --release` made."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from scentswarm_testkit import binary, free_port  # noqa: F401 - used by the tests

REPO = Path(__file__).resolve().parents[3]

#: The run directories below are dated so (SOURCE_DATE_EPOCH): run.mcap's log
#: times start at scenario.toml's time, which is then the same for both.
EPOCH = "1700000000"


def cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """`scentswarm ARGS`, dated by EPOCH; fails with its stderr unless ``check`` is off."""
    p = subprocess.run([binary("scentswarm"), *args], capture_output=True, text=True,
                       env={**os.environ, "SOURCE_DATE_EPOCH": EPOCH})
    if check and p.returncode != 0:
        raise AssertionError(f"scentswarm {' '.join(args)} failed:\n{p.stderr}")
    return p


def files(d: Path) -> dict[str, bytes]:
    """Every file under ``d`` by its path relative to it."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}
