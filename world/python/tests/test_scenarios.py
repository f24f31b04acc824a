"""Scenarios from Python get the command line's checks and its sentences."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import REPO, cli

import scentswarm as ss


def cli_error(*args: str) -> str:
    p = cli("sim", *args, "--out", "/nonexistent/never-written", check=False)
    assert p.returncode != 0
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("scentswarm: "), p.stderr
    return line.removeprefix("scentswarm: ")


BAD_FILES = {
    "unknown field": 'name = "x"\nduration_s = 10\nspeed = 3\n[layout]\nkind = "ring"\ncount = 3\nradius_m = 5\n',
    "bad value": 'name = "x"\nduration_s = -10\n[layout]\nkind = "ring"\ncount = 3\nradius_m = 5\n',
    "not toml": 'name = "x\n',
    "duplicate ids": 'name = "x"\n[[vehicles]]\nid = 1\nx = 0\ny = 0\ntheta_deg = 0\n'
                     '[[vehicles]]\nid = 1\nx = 5\ny = 0\ntheta_deg = 0\n',
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_a_bad_file_gets_the_cli_sentence(case: str, tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(BAD_FILES[case])
    want = cli_error("--scenario", str(f))
    with pytest.raises(ValueError) as e:
        ss.Scenario.load(f)
    assert str(e.value) == want
    assert str(f) in want


def test_a_missing_file_names_it(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="nothing.toml"):
        ss.Scenario.load(tmp_path / "nothing.toml")


@pytest.mark.parametrize("flags, kwargs", [
    (["--duration", "-5"], dict(duration=-5.0)),
    (["--duration", "2.5"], dict(duration=2.5)),
    (["--agents", "3"], dict(agents=3)),
])
def test_a_bad_change_gets_the_cli_sentence(flags: list[str], kwargs: dict) -> None:
    want = cli_error("--scenario", "multi", *flags)
    with pytest.raises(ValueError) as e:
        ss.Scenario.builtin("multi", **kwargs)
    assert str(e.value) == want


def test_bad_keywords_name_themselves() -> None:
    for kwargs, why in [(dict(controller="warp"), "controller='warp'"), (dict(noise="loud"), "noise='loud'"),
                        (dict(agents=0), "agents=0")]:
        with pytest.raises(ValueError, match=why):
            ss.Scenario.builtin("ring", **kwargs)
    with pytest.raises(ValueError, match="no such built-in scenario"):
        ss.Scenario.builtin("spiral")
    with pytest.raises(ValueError, match="threads=0"):
        ss.sim(ss.Scenario.builtin("single"), threads=0)


def test_a_scenario_file_and_its_changes() -> None:
    s = ss.Scenario.load(REPO / "deploy" / "scenarios" / "two-controllers.toml", seed=8, duration=30.0)
    assert s.seed == 8 and s.duration_s == 30.0 and len(s) == len(s.ids) > 1
    assert "duration_s = 30" in s.to_toml()
    assert {c for _, c in s.controllers} >= {"exact", "fuzzy"} or len({c for _, c in s.controllers}) > 1


def test_the_exports_are_the_cli_exports(tmp_path: Path) -> None:
    assert ss.export.fis() == cli("export", "--format", "fis").stdout
    assert ss.export.fll("min") == cli("export", "--format", "fll", "--and", "min").stdout
    cli("export", "--format", "c", "--out", str(tmp_path / "c"))
    got = ss.export.c()
    assert sorted(got) == sorted(p.name for p in (tmp_path / "c").iterdir())
    for name, text in got.items():
        assert text == (tmp_path / "c" / name).read_text()
    with pytest.raises(ValueError, match="unknown AND method"):
        ss.export.fis("max")
