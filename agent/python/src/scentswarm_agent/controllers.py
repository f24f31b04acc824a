"""The exact potential-field controller (paper §3, docs/model.md §3) and the 75-rule
Sugeno fuzzy controller built from it (paper §4), written from the model: the
same operations in the same order as the Rust ones, so they agree to the last
bits or nearly (the sine and cosine come from the C library here, from a pure
Rust libm there)."""

from __future__ import annotations

import math
from dataclasses import dataclass

TAU = 2.0 * math.pi
RAD_PER_DEG = math.pi / 180.0
DEG_PER_RAD = 180.0 / math.pi
BEARING_PEAKS_DEG = (0.0, 90.0, 180.0, 270.0, 360.0)
RANGE_PEAKS_M = (1.5, 3.0, 10.0)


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
class Measurement:
    """What a vehicle measured: angles wrapped to [0, 2π); ``contact`` is
    (range m, bearing rad) of the nearest neighbour in range, or None."""

    goal_bearing: float
    contact: tuple[float, float] | None


def _rem_euclid(x: float, m: float) -> float:
    r = math.fmod(x, m)
    return r + abs(m) if r < 0.0 else r


def wrap_two_pi(angle: float) -> float:
    """An angle wrapped into [0, 2π)."""
    if 0.0 <= angle < TAU:
        return angle
    if -TAU <= angle < 0.0:
        w = angle + TAU
        return 0.0 if w >= TAU else w
    if TAU <= angle < 2.0 * TAU:
        return angle - TAU
    w = _rem_euclid(angle, TAU)
    return 0.0 if w >= TAU else w


def saturate(u1: float, u2: float, v_max: float) -> tuple[float, float]:
    """Both wheels scaled by v_max / max(|u1|, |u2|) when that exceeds v_max."""
    peak = max(abs(u1), abs(u2))
    if peak > v_max:
        s = v_max / peak
        return u1 * s, u2 * s
    return u1, u2


class Exact:
    """Attraction k(cos φ, sin φ), minus k·c2/r³ (cos α, sin α) from the
    neighbour, through P's change of variables, saturated."""

    def __init__(self, params: Params):
        self.p = params

    def command(self, goal_bearing: float, contact: tuple[float, float] | None) -> tuple[float, float]:
        p = self.p
        vx, vy = p.k_m_s * math.cos(goal_bearing), p.k_m_s * math.sin(goal_bearing)
        if contact is not None:
            r, alpha = contact
            push = p.k_m_s * p.c2_m3 / (r * r * r)
            vx -= push * math.cos(alpha)
            vy -= push * math.sin(alpha)
        lever = p.wheel_base_m / (2.0 * p.a_m)
        return saturate(vx - lever * vy, vx + lever * vy, p.v_max_m_s)

    def __call__(self, m: Measurement) -> tuple[float, float]:
        return self.command(m.goal_bearing, m.contact)


def _bearing_cell(deg: float) -> tuple[int, float]:
    s = min(max(deg * (1.0 / 90.0), 0.0), 4.0)
    i = min(int(s), 3)
    return i, s - i


def _range_cell(r: float) -> tuple[int, float]:
    r = min(max(r, RANGE_PEAKS_M[0]), RANGE_PEAKS_M[2])
    if r < RANGE_PEAKS_M[1]:
        return 0, (r - RANGE_PEAKS_M[0]) * (1.0 / (RANGE_PEAKS_M[1] - RANGE_PEAKS_M[0]))
    return 1, (r - RANGE_PEAKS_M[1]) * (1.0 / (RANGE_PEAKS_M[2] - RANGE_PEAKS_M[1]))


class Fuzzy:
    """The 75-rule table (the saturated exact controller at every grid point
    (φ_i, α_j, r_l)) evaluated with product AND: trilinear interpolation."""

    def __init__(self, params: Params):
        exact = Exact(params)
        self.table = [
            [[exact.command(phi * RAD_PER_DEG, (r, alpha * RAD_PER_DEG)) for r in RANGE_PEAKS_M]
             for alpha in BEARING_PEAKS_DEG]
            for phi in BEARING_PEAKS_DEG
        ]

    def inputs(self, m: Measurement) -> tuple[float, float, float]:
        deg = lambda rad: min(wrap_two_pi(rad) * DEG_PER_RAD, 360.0)  # noqa: E731
        if m.contact is None:
            return deg(m.goal_bearing), 0.0, RANGE_PEAKS_M[2]
        r, alpha = m.contact
        return deg(m.goal_bearing), deg(alpha), min(max(r, RANGE_PEAKS_M[0]), RANGE_PEAKS_M[2])

    def evaluate(self, phi_deg: float, alpha_deg: float, r_m: float) -> tuple[float, float]:
        (i, ti), (j, tj), (l, tl) = _bearing_cell(phi_deg), _bearing_cell(alpha_deg), _range_cell(r_m)

        def lerp(a, b, t):
            return a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])

        def edge(row, dj):
            cell = row[j + dj]
            return lerp(cell[l], cell[l + 1], tl)

        near, far = self.table[i], self.table[i + 1]
        a = lerp(edge(near, 0), edge(near, 1), tj)
        b = lerp(edge(far, 0), edge(far, 1), tj)
        return lerp(a, b, ti)

    def __call__(self, m: Measurement) -> tuple[float, float]:
        return self.evaluate(*self.inputs(m))


BUILT_IN = {"exact": Exact, "fuzzy": Fuzzy}
