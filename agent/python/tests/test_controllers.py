"""The Python controllers against `scentswarm eval` (the Rust ones) on 20 000
random inputs, inside and outside the usual ranges."""

from __future__ import annotations

import math
import random
import subprocess

import pytest
from conftest import binary

from scentswarm_agent import Exact, Fuzzy, Measurement, Params


@pytest.mark.parametrize("name,cls", [("exact", Exact), ("fuzzy", Fuzzy)])
def test_python_and_rust_controllers_agree(name: str, cls: type) -> None:
    rng = random.Random(7)
    rows = [(rng.uniform(-30, 400), rng.uniform(-30, 400), rng.choice(["", repr(rng.uniform(0.05, 12))]))
            for _ in range(20000)]
    text = "phi_deg,alpha_deg,r_m\n" + "".join(f"{p!r},{a!r},{r}\n" for p, a, r in rows)
    out = subprocess.run([binary("scentswarm"), "eval", "--controller", name], input=text,
                         capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0] == "u1,u2" and len(out) == len(rows) + 1
    c = cls(Params())
    worst = 0.0
    for (p, a, r), line in zip(rows, out[1:]):
        u1, u2 = map(float, line.split(","))
        m = Measurement(p * math.pi / 180.0, None if r == "" else (float(r), a * math.pi / 180.0))
        g = c(m)
        worst = max(worst, abs(g[0] - u1), abs(g[1] - u2))
    assert worst <= 1e-12, f"{name}: worst difference {worst} m/s"
