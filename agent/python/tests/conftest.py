"""Binaries: ``$SCENTSWARM_BIN`` (default: ``target/release`` of this repository)."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
BIN = Path(os.environ.get("SCENTSWARM_BIN", REPO / "target" / "release"))


def binary(name: str) -> str:
    path = BIN / name
    if not path.is_file():
        raise RuntimeError(f"{path} is missing: build it with `cargo build --release --workspace`")
    return str(path)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def repo() -> Path:
    return REPO
