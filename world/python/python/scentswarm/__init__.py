"""scentswarm from Python: the in-process simulator of ``scentswarm sim``.

    import scentswarm as ss

    s = ss.Scenario.builtin("multi", controller="fuzzy")
    run = ss.sim(s, seed=7)
    run.trajectory["x_p"], run.events, run.metrics
    run.save("runs/multi-7")                   # what `scentswarm sim --out` writes

A controller of your own has the Python agent's shape (``scentswarm_agent.run``
takes the same): a factory called once with the vehicle's spawn record that
returns ``control(measurement) -> (u1, u2)``::

    ss.sim(s, controllers={4: my_factory})     # one vehicle, several, or all
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Union

from . import controllers, export
from ._native import (
    TRAJECTORY_HEADER,
    BuiltInController,
    Measurement,
    Run,
    Scenario,
    __version__,
)
from ._native import run as _run
from ._types import Params, SpawnRecord

#: A controller factory: the spawn record in, ``control(measurement) -> (u1, u2)`` out.
Factory = Callable[[SpawnRecord], Callable[[Measurement], "tuple[float, float]"]]

Controllers = Union[Factory, str, Mapping[int, Union[Factory, str]]]


def _factories(s: Scenario, given: Controllers) -> dict[int, Factory | str]:
    if callable(given) or isinstance(given, str):
        return {i: given for i in s.ids}
    if isinstance(given, Mapping):
        return dict(given)
    raise TypeError("controllers: a factory, a built-in's name, or {vehicle id: factory}")


def _control(record: SpawnRecord, factory: Factory | str):
    if isinstance(factory, str):
        if factory not in controllers.BUILT_IN:
            raise ValueError(f"controllers: unknown controller {factory!r} (expected one of {sorted(controllers.BUILT_IN)})")
        factory = controllers.BUILT_IN[factory]
    try:
        return factory(record)
    except Exception as e:
        if hasattr(e, "add_note"):
            e.add_note(f"raised by the controller factory of vehicle {record.id}")
        raise


def sim(
    scenario: Scenario,
    *,
    seed: int | None = None,
    duration: float | None = None,
    noise: str | None = None,
    threads: int | None = None,
    controllers: Controllers | None = None,
    record: bool = True,
) -> Run:
    """Runs ``scenario`` in process, as ``scentswarm sim`` does, and returns the run.

    ``seed``, ``duration`` (s) and ``noise`` ("paper" or "none") change the
    scenario as the command line's flags do; ``threads`` (1 to 1024, default
    one per core) spreads a swarm of 4 096 vehicles or more, the run the same
    bit for bit on any number. ``controllers`` drives vehicles from Python: a
    factory (or a built-in's name) for every vehicle, or {vehicle id: factory}.
    Without ``record`` only the metrics are kept.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"sim: a Scenario (Scenario.builtin or Scenario.load), not {type(scenario).__name__}")
    s = scenario
    if seed is not None or duration is not None or noise is not None:
        s = scenario.adjusted(seed=seed, duration=duration, noise=noise)
    controls = None
    if controllers is not None:
        ids = set(s.ids)
        controls = {}
        for vid, factory in _factories(s, controllers).items():
            if vid not in ids:
                raise ValueError(f"controllers: the scenario has no vehicle {vid!r}")
            controls[vid] = _control(SpawnRecord.from_json(s.spawn_record(vid)), factory)
    return _run(s, threads=threads, controls=controls, record=record)


__all__ = [
    "TRAJECTORY_HEADER", "BuiltInController", "Factory", "Measurement", "Params", "Run", "Scenario",
    "SpawnRecord", "__version__", "controllers", "export", "sim",
]
