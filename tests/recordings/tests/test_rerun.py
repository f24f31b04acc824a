"""Rerun opens run.mcap too: `rerun mcap convert` turns /tf into Transform3D
rows (one per vehicle and sample) and /events into TextLog rows (one per line
of events.jsonl), and the converted recording verifies."""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

from scentswarm_recordings.harness import binary, run

ROWS = re.compile(r"with (\d+) rows .* - (/\S+) - data columns: \[([^\]]*)\]")


def test_rerun_reads_the_transforms_and_the_log(tmp_path: Path) -> None:
    # The venv's own rerun (pip rerun-sdk, a dependency of this package), else PATH's.
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    assert rerun, "rerun (pip rerun-sdk, a dependency of this package) is not installed"
    out = tmp_path / "sim"
    r = run([binary("scentswarm"), "sim", "--scenario", "deploy/scenarios/lossy-multi.toml", "--duration", "120", "--out", str(out)])
    assert r.returncode == 0, r.stderr
    rrd = tmp_path / "run.rrd"
    r = run([rerun, "mcap", "convert", str(out / "run.mcap"), "-o", str(rrd)])
    assert r.returncode == 0, r.stderr
    r = run([rerun, "rrd", "verify", str(rrd)])
    assert r.returncode == 0, r.stdout + r.stderr
    r = run([rerun, "rrd", "print", str(rrd)])
    assert r.returncode == 0, r.stderr
    rows: dict[tuple[str, str], int] = {}
    for n, entity, columns in ROWS.findall(r.stdout):
        key = (entity, columns.split(":")[0])
        rows[key] = rows.get(key, 0) + int(n)
    events = len((out / "events.jsonl").read_text().splitlines())
    assert rows.get(("/tf", "Transform3D")) == 121 * 10, rows
    assert rows.get(("/events", "TextLog")) == events, rows
