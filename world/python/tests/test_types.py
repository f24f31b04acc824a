"""The type hints are the module: mypy's stubtest compares _native.pyi with
the extension as it loads, and mypy checks the package's own Python."""

from __future__ import annotations

import subprocess
import sys
import tempfile


def mypy(*args: str) -> str:
    # Outside the repository, so that the installed package is the one checked.
    p = subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=tempfile.gettempdir())
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_the_stubs_match_the_extension() -> None:
    assert "Success" in mypy("mypy.stubtest", "scentswarm")


def test_the_package_type_checks() -> None:
    assert "Success" in mypy("mypy", "-p", "scentswarm")
