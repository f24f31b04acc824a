"""`Run.save` writes the run directory `scentswarm sim` writes, file for file
and byte for byte, on one thread and on two."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from conftest import EPOCH, cli, files

import scentswarm as ss

CASES = {
    "multi": (["--scenario", "multi"], dict()),
    "single": (["--scenario", "single", "--controller", "fuzzy"], dict(controller="fuzzy")),
    "random-1000": (["--scenario", "random", "--agents", "1000", "--duration", "60"],
                    dict(agents=1000, duration=60.0)),
    # Spread over the threads (from 4 096 vehicles on).
    "random-5000": (["--scenario", "random", "--agents", "5000", "--duration", "3"],
                    dict(agents=5000, duration=3.0)),
}


@pytest.fixture(autouse=True)
def dated(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", EPOCH)


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("case", CASES)
def test_save_equals_the_command_line(case: str, threads: int, tmp_path: Path) -> None:
    flags, kwargs = CASES[case]
    name = flags[1]
    cli("sim", *flags, "--seed", "5", "--threads", str(threads), "--out", str(tmp_path / "cli"))
    run = ss.sim(ss.Scenario.builtin(name, **kwargs), seed=5, threads=threads)
    run.save(tmp_path / "py")
    want, got = files(tmp_path / "cli"), files(tmp_path / "py")
    assert sorted(got) == sorted(want)
    assert {"scenario.toml", "trajectory.csv", "events.jsonl", "metrics.json", "run.mcap"} <= set(got)
    assert len(want["trajectory.csv"]) > 10_000
    differ = [f for f in want if want[f] != got[f]]
    assert not differ, f"{case} on {threads} threads: {differ} differ"


def test_a_saved_run_is_read_by_check_and_export(tmp_path: Path) -> None:
    ss.sim(ss.Scenario.builtin("multi", duration=60.0), seed=3).save(tmp_path / "run")
    assert "passed" in cli("check", str(tmp_path / "run")).stdout.lower()
    cli("export", "--format", "mcap", str(tmp_path / "run"), "--out", str(tmp_path / "again.mcap"))
    assert (tmp_path / "again.mcap").read_bytes() == (tmp_path / "run" / "run.mcap").read_bytes()


def test_a_bad_source_date_epoch_is_refused_with_its_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    run = ss.sim(ss.Scenario.builtin("single", duration=5.0))
    with pytest.raises(OSError, match="SOURCE_DATE_EPOCH"):
        run.save(tmp_path / "run")
    os.environ.pop("SOURCE_DATE_EPOCH", None)
