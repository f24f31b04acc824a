"""The built-in controllers as factories, the same shape as a controller of
your own: ``factory(record) -> control(measurement) -> (u1, u2)``. Each
computes exactly what the built-in agent computes (Rust, the same bits), so a
controller of yours can be compared with them in one run::

    ss.sim(s, controllers={4: ss.controllers.fuzzy, 5: mine})
"""

from __future__ import annotations

from typing import Callable

from ._native import BuiltInController, Measurement
from ._types import SpawnRecord

Control = Callable[[Measurement], "tuple[float, float]"]


def exact(record: SpawnRecord) -> BuiltInController:
    """The exact potential-field controller (paper §3)."""
    return BuiltInController(record.to_json(), "exact")


def fuzzy(record: SpawnRecord) -> BuiltInController:
    """The 75-rule Sugeno fuzzy controller (paper §4), with the record's AND."""
    return BuiltInController(record.to_json(), "fuzzy")


def kalman(record: SpawnRecord) -> BuiltInController:
    """The exact controller on an EKF estimate of the goal bearing (paper §7);
    it keeps its filter between calls."""
    return BuiltInController(record.to_json(), "kalman")


def fuzzy_fixed(record: SpawnRecord) -> BuiltInController:
    """The fuzzy controller in fixed point, as the exported C computes it."""
    return BuiltInController(record.to_json(), "fuzzy-fixed")


#: The built-in factories by the name a scenario gives them.
BUILT_IN: dict[str, Callable[[SpawnRecord], BuiltInController]] = {
    "exact": exact, "fuzzy": fuzzy, "kalman": kalman, "fuzzy-fixed": fuzzy_fixed,
}

__all__ = ["BUILT_IN", "Control", "exact", "fuzzy", "fuzzy_fixed", "kalman"]
