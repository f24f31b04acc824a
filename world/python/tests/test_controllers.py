"""Controllers written in Python, in process: the exact law written from the
paper gives the built-in's run; the built-ins called from Python give it bit
for bit; a controller that fails stops the run, saying which vehicle."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

import scentswarm as ss


def exact_law(record: ss.SpawnRecord):
    """The paper's exact controller (eqs. 3.4, 3.5, saturation of §5), in Python."""
    p = record.params

    def control(m: ss.Measurement) -> tuple[float, float]:
        vx, vy = p.k_m_s * math.cos(m.goal_bearing), p.k_m_s * math.sin(m.goal_bearing)
        if m.contact is not None:
            r, alpha = m.contact
            push = p.k_m_s * p.c2_m3 / (r * r * r)
            vx, vy = vx - push * math.cos(alpha), vy - push * math.sin(alpha)
        lever = p.wheel_base_m / (2.0 * p.a_m)
        u1, u2 = vx - lever * vy, vx + lever * vy
        peak = max(abs(u1), abs(u2))
        if peak > p.v_max_m_s:
            u1, u2 = u1 * (p.v_max_m_s / peak), u2 * (p.v_max_m_s / peak)
        return u1, u2

    return control


def positions(run: ss.Run) -> np.ndarray:
    return np.stack([run.grid("x_c"), run.grid("y_c")])


def test_the_exact_law_in_python_gives_the_built_in_run_to_1e_9_m() -> None:
    s = ss.Scenario.builtin("multi", controller="exact")
    built_in = ss.sim(s, seed=4)
    python = ss.sim(s, seed=4, controllers=exact_law)
    gap = np.abs(positions(built_in) - positions(python)).max()
    assert gap < 1e-9, gap
    # Not trivially: the vehicles moved and met.
    assert np.abs(positions(built_in)[:, -1] - positions(built_in)[:, 0]).max() > 10.0
    assert np.isfinite(built_in.trajectory["range"]).any()


@pytest.mark.parametrize("name", ["exact", "fuzzy", "kalman", "fuzzy-fixed"])
def test_the_built_ins_called_from_python_give_the_run_bit_for_bit(name: str) -> None:
    s = ss.Scenario.builtin("multi", controller=name, duration=120.0)
    a = ss.sim(s, seed=9)
    b = ss.sim(s, seed=9, controllers=ss.controllers.BUILT_IN[name])
    for col in ("x_c", "y_c", "theta", "u1", "u2"):
        assert np.array_equal(a.trajectory[col], b.trajectory[col]), col


def test_one_vehicle_in_python_beside_built_ins() -> None:
    s = ss.Scenario.builtin("multi", controller="fuzzy", duration=60.0)
    still = ss.sim(s, controllers={4: lambda record: (lambda m: (0.0, 0.0))})
    i = still.ids.index(4)
    x = still.grid("x_c")
    assert np.all(x[:, i] == x[0, i]), "vehicle 4 was held still"
    assert np.abs(x[-1] - x[0]).max() > 1.0, "the others drove"
    assert np.all(still.grid("u1")[1:, i] == 0.0)


def test_a_built_in_controller_is_a_callable() -> None:
    s = ss.Scenario.builtin("single")
    record = ss.SpawnRecord.from_json(s.spawn_record(s.ids[0]))
    f = ss.controllers.fuzzy(record)
    u1, u2 = f(ss.Measurement(math.pi / 2, None))
    assert u2 > u1, "a goal on the left turns left"
    e = ss.controllers.exact(record)(ss.Measurement(0.0, (3.0, math.pi)))
    assert e == exact_law(record)(ss.Measurement(0.0, (3.0, math.pi)))


def test_the_spawn_record_is_the_python_agents() -> None:
    import scentswarm_agent

    assert [f.name for f in fields(ss.SpawnRecord)] == [f.name for f in fields(scentswarm_agent.SpawnRecord)]
    assert [(f.name, f.default) for f in fields(ss.Params)] == [(f.name, f.default) for f in fields(scentswarm_agent.Params)]
    assert [f.name for f in fields(scentswarm_agent.Measurement)] == ["goal_bearing", "contact"]
    m = ss.Measurement(1.0, (2.0, 3.0))
    assert (m.goal_bearing, m.contact) == (1.0, (2.0, 3.0)) and m == ss.Measurement(1.0, (2.0, 3.0))


class Boom(RuntimeError):
    pass


def test_a_controller_that_raises_stops_the_run_with_its_exception_and_vehicle() -> None:
    def factory(record):
        def control(m):
            raise Boom("no idea")
        return control

    with pytest.raises(Boom, match="no idea") as e:
        ss.sim(ss.Scenario.builtin("multi"), controllers={7: factory})
    assert any("vehicle 7 at sample 0" in n for n in getattr(e.value, "__notes__", [])), e.value


def test_a_factory_that_raises_names_its_vehicle() -> None:
    def factory(record):
        raise KeyError("missing")

    with pytest.raises(KeyError) as e:
        ss.sim(ss.Scenario.builtin("multi"), controllers={3: factory})
    assert any("vehicle 3" in n for n in getattr(e.value, "__notes__", []))


@pytest.mark.parametrize("answer, why", [
    ((math.nan, 0.0), "u1 = NaN: wheel speeds are finite numbers"),
    ((0.0, math.inf), "u2 = inf: wheel speeds are finite numbers"),
    ((0.1, 0.2, 0.3), "returns two wheel speeds"),
    (0.1, "returns two wheel speeds"),
    (None, "returns two wheel speeds"),
    (("fast", 0.1), "u1 is not a number"),
])
def test_a_bad_answer_is_a_value_error_that_names_the_vehicle(answer, why) -> None:
    with pytest.raises(ValueError) as e:
        ss.sim(ss.Scenario.builtin("multi"), controllers={5: lambda r: (lambda m: answer)})
    assert "vehicle 5 at sample 0" in str(e.value) and why in str(e.value), str(e.value)


def test_answers_as_lists_and_numpy_are_taken_and_limited_to_v_max() -> None:
    s = ss.Scenario.builtin("single", duration=10.0)
    fast = ss.sim(s, controllers=lambda r: (lambda m: np.array([5.0, 5.0])))
    assert np.all(fast.grid("u1")[:-1] == 0.45)
    listed = ss.sim(s, controllers=lambda r: (lambda m: [0.2, 0.1]))
    assert np.all(listed.grid("u2")[:-1] == 0.1)


@pytest.mark.parametrize("controllers, why", [
    ({99: ss.controllers.exact}, "no vehicle 99"),
    ({1: "warp"}, "unknown controller 'warp'"),
    ({1: 42}, "not callable"),
    (3.5, "a factory"),
])
def test_bad_controllers_are_refused(controllers, why) -> None:
    with pytest.raises((ValueError, TypeError), match=why):
        ss.sim(ss.Scenario.builtin("multi"), controllers=controllers)


def test_python_controllers_with_faults_are_refused_saying_what_to_do() -> None:
    from conftest import REPO

    s = ss.Scenario.load(REPO / "deploy" / "scenarios" / "lossy-multi.toml")
    assert s.has_faults
    with pytest.raises(ValueError, match="without its faults"):
        ss.sim(s, controllers=ss.controllers.exact)
