"""The spawn record (PROTOCOL.md §4), read strictly: a field we do not know,
a missing one, another vehicle or another wire version is refused."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields

from .controllers import Params
from .wire import WIRE_VERSION

CONTROLLERS = ("exact", "fuzzy", "kalman", "fuzzy-fixed", "external")
_TOP = {"wire_version", "id", "controller", "params", "fuzzy_and", "kalman", "sample_period_s", "ekf_prior"}
_KALMAN = {"measurement_var", "input_var", "initial_var", "prior_error_x_m", "prior_error_y_m", "prior_error_theta_deg"}
_POSE = {"x_c", "y_c", "theta"}


class SpawnError(ValueError):
    """Why a spawn record is refused."""


@dataclass(frozen=True)
class SpawnRecord:
    id: int
    controller: str
    params: Params
    fuzzy_and: str
    kalman: dict[str, float]
    sample_period_s: float
    ekf_prior: dict[str, float]


def _exactly(obj: object, keys: set[str], what: str) -> dict:
    if not isinstance(obj, dict):
        raise SpawnError(f"{what} is not an object")
    if set(obj) != keys:
        extra, missing = sorted(set(obj) - keys), sorted(keys - set(obj))
        raise SpawnError(f"{what}: unknown fields {extra}, missing {missing}")
    return obj


def _number(v: object, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SpawnError(f"{what} is not a finite number")
    return float(v)


def decode(payload: bytes, want_id: int) -> SpawnRecord:
    """The record of vehicle ``want_id`` from the world's JSON, or SpawnError."""
    try:
        r = json.loads(payload)
    except (ValueError, UnicodeDecodeError) as e:
        raise SpawnError(f"not JSON: {e}") from None
    _exactly(r, _TOP, "spawn record")
    if r["wire_version"] != WIRE_VERSION:
        raise SpawnError(f"the world speaks wire version {r['wire_version']}, this agent {WIRE_VERSION}")
    if r["id"] != want_id:
        raise SpawnError(f"spawn record is for vehicle {r['id']}, not {want_id}")
    if r["controller"] not in CONTROLLERS:
        raise SpawnError(f"unknown controller {r['controller']!r}")
    if r["fuzzy_and"] not in ("prod", "min"):
        raise SpawnError(f"unknown fuzzy AND {r['fuzzy_and']!r}")
    names = {f.name for f in fields(Params)}
    p = _exactly(r["params"], names, "params")
    params = Params(**{k: _number(v, f"params.{k}") for k, v in p.items()})
    kalman = {k: _number(v, f"kalman.{k}") for k, v in _exactly(r["kalman"], _KALMAN, "kalman").items()}
    prior = {k: _number(v, f"ekf_prior.{k}") for k, v in _exactly(r["ekf_prior"], _POSE, "ekf_prior").items()}
    return SpawnRecord(r["id"], r["controller"], params, r["fuzzy_and"], kalman,
                       _number(r["sample_period_s"], "sample_period_s"), prior)
