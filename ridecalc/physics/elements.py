"""Suspension and tyre elements, one implementation each, used by every model.

Units are SI throughout (m, N, s); the YAML's N/mm, mm and N s/mm are converted on the way in.
Sign conventions: a spring deflection ``D`` and a wheel travel ``W`` are positive in compression,
measured from full extension; a damper velocity is positive in bump (compression); a tyre
deflection is positive when the tyre is squashed.

Each element is a small frozen dataclass holding its parameters (what a reader looks at) plus a
compiled scalar force law (what the quasi-static solver and the time-domain kernel call). The laws
are written with ``max``/``min`` only, so that they are continuous and compile with numba; the
quasi-static solver and the dynamic models call the same functions.
"""

from __future__ import annotations

import functools

from dataclasses import dataclass

import numpy as np
from numba import njit

MM = 1e-3
G = 9.80665
NEVER = float("inf")  # a contact that never happens: no bump stop to touch, no damper knee to pass

# Uniform wheel-travel grid on which every motion ratio (constant or tabled) is integrated to a
# spring deflection D(W) = integral dW / MR(W). A constant ratio gives an exactly linear D(W).
W_GRID_START_M = -0.050
W_GRID_STEP_M = 0.00025
W_GRID_N = 801


@njit(cache=True, error_model="numpy")
def bump_force(x, e1, e2, e3, e4):
    """Eq. 11 bump-stop force and stiffness at the spring for compression ``x`` past contact."""
    if x <= 0.0:
        return 0.0, 0.0
    f = ((((e4 * x) + e3) * x + e2) * x + e1) * x
    k = (((4.0 * e4 * x) + 3.0 * e3) * x + 2.0 * e2) * x + e1
    return f, k


@njit(cache=True, error_model="numpy")
def spring_unit_force(d, preload, k, d_bump, e1, e2, e3, e4, k_stop):
    """Eqs. 10-11: force and stiffness of a spring/gas unit at the spring, deflection ``d``.

    Below full extension (d < 0) the unit sits on its droop stop of stiffness ``k_stop``: this is
    the "rigid up to the preload" of Eq. 10, made finite so that a time-domain model can integrate it.
    ``d_bump`` is the deflection where the bump stop touches (static deflection + gap).
    """
    if d >= 0.0:
        f = preload + k * d
        kk = k
    else:
        f = preload + k_stop * d
        kk = k_stop
    fb, kb = bump_force(d - d_bump, e1, e2, e3, e4)
    return f + fb, kk + kb


@njit(cache=True, error_model="numpy")
def motion_ratio_map(w, d_tab):
    """Spring deflection D(W), dD/dW (= 1/MR) and d2D/dW2 from the unit's tabulated grid (Eq. 12).

    ``d_tab`` holds D at the grid's nodes, then dD/dW there; between nodes D is the cubic Hermite
    patch of both, so D and 1/MR are continuous and Newton's Jacobian has no steps (a constant
    ratio stays exactly linear). Beyond the grid D goes on linearly with the end's slope.
    """
    x = (w - W_GRID_START_M) / W_GRID_STEP_M
    n = W_GRID_N
    if x <= 0.0:
        return d_tab[0] + d_tab[n] * (w - W_GRID_START_M), d_tab[n], 0.0
    if x >= n - 1:
        d_end = d_tab[n - 1] + d_tab[2 * n - 1] * (w - (W_GRID_START_M + (n - 1) * W_GRID_STEP_M))
        return d_end, d_tab[2 * n - 1], 0.0
    i = int(x)
    if i > n - 2:
        i = n - 2
    t = x - i
    h = W_GRID_STEP_M
    s0 = d_tab[n + i]
    s1 = d_tab[n + i + 1]
    mean = (d_tab[i + 1] - d_tab[i]) / h
    c2 = 3.0 * mean - 2.0 * s0 - s1
    c3 = s0 + s1 - 2.0 * mean
    d = d_tab[i] + h * t * (s0 + t * (c2 + t * c3))
    return d, s0 + t * (2.0 * c2 + 3.0 * c3 * t), (2.0 * c2 + 6.0 * c3 * t) / h


@njit(cache=True, error_model="numpy")
def third_element_force(w, mr, preload, k, d_engage, d_bump, e1, e2, e3, e4, k_stop):
    """Force and rate at the wheel (whole axle) of a third (heave) element at axle travel ``w``.

    Its deflection is ``w / mr - d_engage``; below engagement it carries no load (never pulls).
    """
    d = w / mr - d_engage
    f, kk = spring_unit_force(d, preload, k, d_bump, e1, e2, e3, e4, k_stop)
    if f <= 0.0:
        return 0.0, 0.0
    return f / mr, kk / (mr * mr)


@njit(cache=True, error_model="numpy")
def damper_force(v, c_bump, c_rebound, knee, c_bump_high, c_rebound_high, mult):
    """Damper force at the spring for velocity ``v`` (bump > 0): two slopes each way, a knee."""
    if v >= 0.0:
        if v <= knee:
            return mult * c_bump * v
        return mult * (c_bump * knee + c_bump_high * (v - knee))
    if v >= -knee:
        return mult * c_rebound * v
    return mult * (-c_rebound * knee + c_rebound_high * (v + knee))


@njit(cache=True, error_model="numpy")
def tyre_rate(v, k0, t2, t3):
    """Eq. 15 radial stiffness [N/m] at speed ``v`` [m/s]; ``k0`` holds t1*IP + t4 + t5*|camber|."""
    return k0 + t2 * v * v + t3 * v


@njit(cache=True, error_model="numpy")
def tyre_growth(v, t7, t8):
    """Eq. 15 speed-dependent part of the radial deflection [m] (negative = the tyre grows)."""
    return t7 * v * v + t8 * v


@njit(cache=True, error_model="numpy")
def tyre_force(deflection, v, k0, t2, t3, t7, t8):
    """Tyre load [N] from its radial deflection; zero once the tyre leaves the ground."""
    f = tyre_rate(v, k0, t2, t3) * (deflection - tyre_growth(v, t7, t8))
    return f if f > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def plank_force(rh, rate, k, c):
    """Plank (skid block) contact force [N, up] at ride height ``rh`` [m] (below 0: pressed into
    the road) closing at ``rate`` [m/s: the body point's vertical speed less the road's], and its
    slope per metre of ride height; it pushes, never pulls."""
    if rh < 0.0:
        f = -k * rh - c * rate
        if f > 0.0:
            return f, -k
    return 0.0, 0.0


# --- parameter holders ------------------------------------------------------------------------
@dataclass(frozen=True)
class BumpStop:
    """Progressive rubber bump stop, Eq. 11; coefficients e1..e4 in N/mm^k at the spring."""

    gap_mm: float
    coefficients: tuple[float, ...]

    def si(self) -> tuple[float, float, float, float]:
        e = list(self.coefficients) + [0.0] * (4 - len(self.coefficients))
        return tuple(e[k] * 1000.0 ** (k + 1) for k in range(4))  # N/m^k


def stop_si(stop: BumpStop | None) -> tuple[float, tuple[float, float, float, float]]:
    """A bump stop's gap [m] and coefficients [N/m^k]; none: a gap never closed and no force."""
    if stop is None:
        return NEVER, (0.0, 0.0, 0.0, 0.0)
    return stop.gap_mm * MM, stop.si()


@dataclass(frozen=True)
class MotionRatio:
    """MR = dW/dD (Eq. 12): constant, or a table of (wheel travel mm, MR)."""

    table: tuple[tuple[float, float], ...]

    @classmethod
    def constant(cls, mr: float) -> "MotionRatio":
        return cls(((0.0, mr), (1.0, mr)))

    @property
    def is_constant(self) -> bool:
        return len({r[1] for r in self.table}) == 1

    def at(self, w_m):
        """MR at wheel travel ``w_m`` [m]: a monotone (PCHIP) curve through the table's rows, so
        that it has no kinks; held at the end values beyond the table."""
        w_mm = np.clip(np.asarray(w_m, dtype=float) / MM, self.table[0][0], self.table[-1][0])
        if len(self.table) == 2 or len({r[1] for r in self.table}) == 1:
            return np.interp(w_mm, [r[0] for r in self.table], [r[1] for r in self.table])
        from scipy.interpolate import PchipInterpolator

        return PchipInterpolator([r[0] for r in self.table], [r[1] for r in self.table])(w_mm)

    def deflection_table(self) -> np.ndarray:
        """D at each node of the shared wheel-travel grid (D(0) = 0), then dD/dW = 1/MR there
        (read-only: one table per ratio, kept; a batch copies it into its own array).

        D is integrated from 1/MR by Simpson's rule over each grid step.
        """
        return _deflection_table(self)


@functools.lru_cache(maxsize=256)
def _deflection_table(mr: MotionRatio) -> np.ndarray:
    w = W_GRID_START_M + W_GRID_STEP_M * np.arange(W_GRID_N)
    inv = 1.0 / mr.at(w)
    mid = 1.0 / mr.at(w[:-1] + 0.5 * W_GRID_STEP_M)
    d = np.concatenate([[0.0], np.cumsum((inv[1:] + 4.0 * mid + inv[:-1]) * (W_GRID_STEP_M / 6.0))])
    i0 = int(round(-W_GRID_START_M / W_GRID_STEP_M))
    out = np.concatenate([d - d[i0], inv])
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Damper:
    """Damper at the spring: bump/rebound slopes below a knee, high-speed slopes above it."""

    bump_n_s_per_mm: float
    rebound_n_s_per_mm: float
    knee_mm_per_s: float | None = None
    bump_high_n_s_per_mm: float | None = None
    rebound_high_n_s_per_mm: float | None = None
    multiplier: float = 1.0

    def si(self) -> tuple[float, float, float, float, float, float]:
        cb, cr = self.bump_n_s_per_mm * 1e3, self.rebound_n_s_per_mm * 1e3
        knee = NEVER if self.knee_mm_per_s is None else self.knee_mm_per_s * MM
        cbh = cb if self.bump_high_n_s_per_mm is None else self.bump_high_n_s_per_mm * 1e3
        crh = cr if self.rebound_high_n_s_per_mm is None else self.rebound_high_n_s_per_mm * 1e3
        return cb, cr, knee, cbh, crh, self.multiplier


@dataclass(frozen=True)
class Tyre:
    """Tyre of Eqs. 14-15 in a straight line (Fy = 0): radial rate and growth with speed."""

    t: tuple[float, ...]
    pressure_bar: float = 0.0
    camber_deg: float = 0.0
    radius_m: float = 0.33
    damping_n_s_per_mm: float = 0.0

    def si(self) -> tuple[float, float, float, float, float]:
        t1, t2, t3, t4, t5, _t6, t7, t8 = self.t
        k0 = (t1 * self.pressure_bar + t4 + t5 * abs(self.camber_deg)) * 1e3
        return k0, t2 * 1e3, t3 * 1e3, t7 * MM, t8 * MM


@dataclass(frozen=True)
class ThirdElement:
    """Heave spring acting on an axle's heave travel, with its own preload, gap and bump stop, and
    optionally a heave damper and a heave inerter on the same travel (connected whatever the spring's
    gap)."""

    spring_n_per_mm: float
    motion_ratio: float = 1.0
    preload_n: float = 0.0
    gap_mm: float = 0.0
    bump_stop: BumpStop | None = None
    damper: "Damper | None" = None
    inerter_kg: float = 0.0  # a heave inerter on the same travel [kg at the element]


@dataclass(frozen=True)
class SpringUnit:
    """Spring + gas unit of one corner (Eqs. 10-13), with its bump stop and motion ratio."""

    spring_n_per_mm: float
    motion_ratio: MotionRatio
    spring_preload_n: float = 0.0
    gas_preload_n: float = 0.0
    bump_stop: BumpStop | None = None
    droop_stop_n_per_mm: float = 1.0e4

    @property
    def preload_n(self) -> float:
        return self.spring_preload_n + self.gas_preload_n
