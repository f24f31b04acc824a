"""The wheel's build reuses the workspace's: maturin builds this package alone,
and cargo resolves features for the packages it builds, so every dependency of
this package must get the features the whole workspace gives it (the `hack-*`
entries of world/python/Cargo.toml). Otherwise `pip install ./world/python`
after `cargo build --release` builds Zenoh and the rest again (5 minutes)."""

from __future__ import annotations

import subprocess

from conftest import REPO


def host() -> str:
    info = subprocess.run(["rustc", "-vV"], capture_output=True, text=True, check=True).stdout
    return next(line.split()[1] for line in info.splitlines() if line.startswith("host:"))


def features(*select: str) -> dict[str, set[str]]:
    out = subprocess.run(
        ["cargo", "tree", "--locked", *select, "-e", "normal,build", "-f", "{p} {f}", "--prefix", "none",
         "--target", host()],
        cwd=REPO, capture_output=True, text=True, check=True).stdout
    seen: dict[str, set[str]] = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) < 2:
            continue
        rest = [x for x in parts[2:] if not (x.startswith("(") or x.endswith(")"))]
        seen.setdefault(" ".join(parts[:2]), set()).update(set(",".join(rest).split(",")) - {""})
    return seen


def test_the_package_alone_gets_the_workspace_features() -> None:
    workspace, alone = features("--workspace"), features("-p", "scentswarm-python")
    assert "zenoh v1.10.2" in alone and "pyo3 v0.30.1" in alone
    differ = {p: sorted(workspace[p] ^ f) for p, f in alone.items() if p in workspace and workspace[p] != f}
    assert not differ, f"add these to world/python/Cargo.toml's hack-* entries: {differ}"
