"""The spawn record a controller factory is called with: the same classes,
fields and meaning as the Python agent's (``scentswarm_agent.SpawnRecord``,
``scentswarm_agent.Params``), so one factory runs in process and as an agent
process unchanged."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

from . import _native


@dataclass(frozen=True)
class Params:
    """The vehicle's parameters, as the spawn record's ``params`` gives them."""

    a_m: float = 0.58
    wheel_base_m: float = 0.58
    k_m_s: float = 0.1136
    c2_m3: float = 10.0
    v_max_m_s: float = 0.45
    body_radius_m: float = 0.35
    sensing_range_m: float = 10.0


@dataclass(frozen=True)
class SpawnRecord:
    """What the world tells a vehicle's controller (PROTOCOL.md §4)."""

    id: int
    controller: str
    params: Params
    fuzzy_and: str
    kalman: dict[str, float]
    sample_period_s: float
    ekf_prior: dict[str, float]

    @classmethod
    def from_json(cls, text: str) -> "SpawnRecord":
        """The record from the world's JSON."""
        r = json.loads(text)
        return cls(r["id"], r["controller"], Params(**r["params"]), r["fuzzy_and"], dict(r["kalman"]),
                   float(r["sample_period_s"]), dict(r["ekf_prior"]))

    def to_json(self) -> str:
        """The world's JSON for this record."""
        d = asdict(self)
        d["wire_version"] = _native.WIRE_VERSION
        return json.dumps(d)
