"""run.mcap of a sim run and of a lockstep `up` run, read with the `mcap` package;
`export --format mcap` on bad run directories."""

from __future__ import annotations

import shutil
from pathlib import Path

from scentswarm_recordings.check import check_run
from scentswarm_recordings.harness import binary, free_port, run


def test_a_sim_run_opens_with_every_channel_sample_and_event(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    # lossy-multi has faults, stale stops and drops: events of every kind.
    r = run([binary("scentswarm"), "sim", "--scenario", "deploy/scenarios/lossy-multi.toml", "--duration", "300", "--out", str(out)])
    assert r.returncode == 0, r.stderr
    counts = check_run(out)
    assert counts == {"samples": 301, "vehicles": 10, "events": counts["events"]}
    assert counts["events"] > 50


def test_a_lockstep_up_run_opens_with_every_channel_sample_and_event(tmp_path: Path) -> None:
    out = tmp_path / "up"
    port = free_port()
    r = run(
        [binary("scentswarm"), "up", "--scenario", "multi", "--controller", "exact", "--duration", "120",
         "--clock", "lockstep", "--run", f"mcap{port}", "--port", str(port), "--rest", "none",
         "--view", "none", "--out", str(out)],
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    counts = check_run(out)
    assert counts["samples"] == 121 and counts["vehicles"] == 10


def test_export_writes_the_same_file_as_the_run(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    assert run([binary("scentswarm"), "sim", "--scenario", "multi", "--duration", "100", "--out", str(out)]).returncode == 0
    again = tmp_path / "again.mcap"
    r = run([binary("scentswarm"), "export", "--format", "mcap", str(out), "--out", str(again)])
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(again)
    assert again.read_bytes() == (out / "run.mcap").read_bytes()


def bad_export(run_dir: Path, out: Path) -> str:
    r = run([binary("scentswarm"), "export", "--format", "mcap", str(run_dir), "--out", str(out)])
    assert r.returncode != 0, f"exported {run_dir}"
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, r.stderr
    assert "panicked" not in r.stderr
    assert not out.exists(), "something was written under the requested name"
    assert not list(out.parent.glob(out.name + "*")), "a part file was left behind"
    return lines[0]


def test_export_of_a_missing_or_truncated_run_directory_is_one_sentence(tmp_path: Path) -> None:
    out = tmp_path / "o" / "x.mcap"
    out.parent.mkdir()
    assert "no such run directory" in bad_export(tmp_path / "missing", out)
    run_dir = tmp_path / "sim"
    assert run([binary("scentswarm"), "sim", "--scenario", "multi", "--duration", "20", "--out", str(run_dir)]).returncode == 0
    # Cut to its header: no samples.
    cut = tmp_path / "cut"
    shutil.copytree(run_dir, cut)
    csv = cut / "trajectory.csv"
    csv.write_text(csv.read_text().splitlines()[0] + "\n")
    assert "holds no samples" in bad_export(cut, out)
    # A row that is not numbers.
    garbled = tmp_path / "garbled"
    shutil.copytree(run_dir, garbled)
    csv = garbled / "trajectory.csv"
    lines = csv.read_text().splitlines()
    lines[3] = lines[3].replace(",", ",x", 1)
    csv.write_text("\n".join(lines) + "\n")
    assert "row 4" in bad_export(garbled, out)
    # No scenario.toml.
    bare = tmp_path / "bare"
    shutil.copytree(run_dir, bare)
    (bare / "scenario.toml").unlink()
    assert "scenario.toml" in bad_export(bare, out)
