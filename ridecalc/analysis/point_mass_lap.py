"""Quasi-steady-state lap of a point mass on a closed track.

The track is its curvature against distance. A race line (x, y) is fitted by a periodic cubic
least-squares spline with a knot every ``KNOT_M`` of its length (a smoothing fixed in metres, so
that the lap does not depend on how densely the line was sampled, and GPS-like noise between the
knots is averaged out), then sampled every ``step_m`` along its arc length; the curvature is
``(x' y'' - y' x'') / (x'^2 + y'^2)^1.5`` of the fit.

The car is a point mass ``m`` with a load-sensitive friction coefficient
``mu(N) = mu0 (1 - k (N / (m g) - 1))`` on the whole normal load ``N = m g + downforce``, its
downforce and drag at each speed from the quasi-static solver (so the ride heights act through
the aero maps), optionally scaled point by point (what the time domain says the car really gets).

At each point: the cornering limit ``m v^2 |kappa| = mu(N) N`` (solved by bisection); forward
from the slowest apex, the drive force ``min(P eta / v, grip left by the friction ellipse)``
against drag and rolling resistance; backward from it, braking ``min(grip left, braking limit)``
plus drag and rolling resistance; the speed is the least of the three. Starting both passes at
the slowest apex at its cornering speed closes the lap consistently (start speed = end speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

G = 9.80665
LAP_STEP_M = 2.0
KNOT_M = 10.0           # knot spacing of the race line's least-squares spline
SPEED_CAP_M_S = 125.0   # 450 kph: the bisection's upper end on a straight
MU_FLOOR = 0.1          # the friction coefficient never falls below this share of mu0


@dataclass(frozen=True)
class Track:
    s_m: np.ndarray             # distance of each point from the start line (uniform step)
    curvature_1_m: np.ndarray   # signed, positive to the left
    length_m: float
    sector_ends_m: tuple[float, ...]

    @property
    def step_m(self) -> float:
        """The mean spacing of the points (each apex is moved onto a point: see _with_apexes)."""
        return self.length_m / self.s_m.size

    @property
    def ds_m(self) -> np.ndarray:
        """The length of each point's step to the next (the last one's back to the start line)."""
        return np.diff(np.append(self.s_m, self.length_m))


def track_from_xy(x, y, step_m: float = LAP_STEP_M, knot_m: float = KNOT_M, sectors: int = 3) -> Track:
    """Track of a closed race line (the last point joins the first)."""
    from scipy.interpolate import splev, splrep

    x, y = np.asarray(x, float), np.asarray(y, float)
    if np.hypot(x[-1] - x[0], y[-1] - y[0]) < 1e-6:
        x, y = x[:-1], y[:-1]
    xy = np.column_stack([np.append(x, x[0]), np.append(y, y[0])])
    u = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(xy[:, 0]), np.diff(xy[:, 1])))])
    # at least two points per knot interval (a sparse line gets fewer knots)
    nk = max(int(round(u[-1] / max(knot_m, 2.0 * u[-1] / x.size))), 8)
    knots = np.linspace(0.0, u[-1], nk + 1)[1:-1]
    tx = splrep(u, xy[:, 0], t=knots, per=True, k=3)
    ty = splrep(u, xy[:, 1], t=knots, per=True, k=3)
    # arc length of the fitted line, on a fine grid, then points every step along it
    fine = np.linspace(0.0, u[-1], 20 * nk + 1)
    speed = np.hypot(splev(fine, tx, 1), splev(fine, ty, 1))
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fine))])
    length = float(arc[-1])

    def curvature(s_m):
        uu = np.interp(s_m, arc, fine)
        dx, dy, ddx, ddy = splev(uu, tx, 1), splev(uu, ty, 1), splev(uu, tx, 2), splev(uu, ty, 2)
        return (dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3

    n = max(int(round(length / step_m)), 16)
    probe = np.linspace(0.0, length, max(int(length / APEX_PROBE_M), n), endpoint=False)
    s = _with_apexes(np.arange(n) * (length / n), length, probe, curvature(probe))
    return Track(s, curvature(s), length, tuple(length * (k + 1) / sectors for k in range(sectors)))


APEX_PROBE_M = 0.25  # where the curvature's peaks are looked for


def _with_apexes(grid, length: float, s_m, kappa) -> np.ndarray:
    """The uniform ``grid`` with each peak of |curvature| (an apex, found on the finer ``s_m``) put
    in place of the grid point nearest to it: the corner's speed limit then holds where the corner is
    tightest, whatever the step (points between the grid's would let the lap cut the apex, faster the
    coarser the step). Each apex stays within half a step of its slot, so the points stay in order."""
    a = np.abs(kappa)
    peak = np.flatnonzero((a > np.roll(a, 1)) & (a >= np.roll(a, -1)))
    step = length / grid.size
    slot = np.rint(s_m[peak] / step).astype(np.int64) % grid.size
    out = grid.copy()
    best = np.zeros(grid.size)
    for k, i in zip(peak, slot):
        if a[k] > best[i] and (i > 0 or s_m[k] < 0.5 * step):  # the start line stays at 0
            out[i], best[i] = s_m[k], a[k]
    return out


def track_from_curvature(s, kappa, step_m: float = LAP_STEP_M, sectors: int = 3) -> Track:
    """Track of curvature against distance. A last row with the first row's curvature closes the lap
    (the lap's length is its distance); otherwise the lap closes from the last row back to the first
    over one more step of the rows' median spacing (a file of points without a closing row)."""
    s, kappa = np.asarray(s, float), np.asarray(kappa, float)
    closed = abs(kappa[-1] - kappa[0]) <= 1e-9
    if not closed:
        s, kappa = np.append(s, s[-1] + float(np.median(np.diff(s)))), np.append(kappa, kappa[0])
    length = float(s[-1] - s[0])
    n = max(int(round(length / step_m)), 16)
    rows = s[:-1] - s[0]  # the last row is the first again
    grid = _with_apexes(np.arange(n) * (length / n), length, rows, kappa[:-1])
    k = np.interp(grid, s - s[0], kappa)
    return Track(grid, k, length, tuple(length * (i + 1) / sectors for i in range(sectors)))


@dataclass(frozen=True)
class LapCar:
    """What the lap needs of a car; downforce and drag [N] on a speed grid [m/s]."""

    mass_kg: float
    power_w: float
    efficiency: float
    mu: float
    load_sensitivity: float
    braking_limit_g: float
    rolling_resistance: float
    speeds_m_s: np.ndarray
    downforce_n: np.ndarray
    drag_n: np.ndarray


@dataclass(frozen=True)
class LapResult:
    track: Track
    speed_m_s: np.ndarray       # at each point
    time_s: np.ndarray          # when each point is passed (0 at the start line)
    lap_time_s: float
    sector_times_s: tuple[float, ...]
    downforce_n: np.ndarray     # what the lap used at each point
    drag_n: np.ndarray
    corner_limit_m_s: np.ndarray

    @property
    def top_speed_kph(self) -> float:
        return float(self.speed_m_s.max() * 3.6)

    @property
    def min_speed_kph(self) -> float:
        return float(self.speed_m_s.min() * 3.6)


@njit(cache=True)
def _aero(v, vg, fz, dg):
    """Downforce and drag at speed ``v`` (linear on the grid, v^2 beyond its end)."""
    n = vg.shape[0]
    if v >= vg[n - 1]:
        r = (v / vg[n - 1]) ** 2
        return fz[n - 1] * r, dg[n - 1] * r
    i = int(np.searchsorted(vg, v)) - 1
    if i < 0:
        i = 0
    w = (v - vg[i]) / (vg[i + 1] - vg[i])
    return fz[i] + w * (fz[i + 1] - fz[i]), dg[i] + w * (dg[i + 1] - dg[i])


@njit(cache=True)
def _grip(m, mu0, ks, fz):
    """Normal load and the force the tyres can give at it."""
    nload = m * G + fz
    mu = mu0 * (1.0 - ks * (nload / (m * G) - 1.0))
    if mu < MU_FLOOR * mu0:
        mu = MU_FLOOR * mu0
    return nload, mu * nload


@njit(cache=True)
def _corner_limits(kappa, m, mu0, ks, vg, fz, dg, fzf, out):
    for i in range(kappa.shape[0]):
        k = abs(kappa[i])
        lo = 0.0
        hi = SPEED_CAP_M_S
        f_hi, _ = _aero(hi, vg, fz, dg)
        _, cap = _grip(m, mu0, ks, f_hi * fzf[i])
        if m * hi * hi * k <= cap:
            out[i] = hi
            continue
        for _ in range(60):
            v = 0.5 * (lo + hi)
            f, _ = _aero(v, vg, fz, dg)
            _, cap = _grip(m, mu0, ks, f * fzf[i])
            if m * v * v * k <= cap:
                lo = v
            else:
                hi = v
        out[i] = lo


@njit(cache=True)
def _longitudinal(v, k, m, mu0, ks, crr, vg, fz, dg, fzf_k, dgf_k):
    """At speed ``v`` and curvature ``k``: the drag and rolling resistance, and the longitudinal
    grip the friction ellipse leaves after the cornering force."""
    f, d = _aero(v, vg, fz, dg)
    nload, cap = _grip(m, mu0, ks, f * fzf_k)
    fy = m * v * v * abs(k)
    return d * dgf_k + crr * nload, cap * np.sqrt(max(0.0, 1.0 - (fy / cap) ** 2))


@njit(cache=True)
def _drive(v, k, m, power, eta, mu0, ks, crr, vg, fz, dg, fzf_k, dgf_k):
    """Forward: the net force at speed ``v`` on a point of curvature ``k`` (power or grip, less drag
    and rolling resistance)."""
    resist, left = _longitudinal(v, k, m, mu0, ks, crr, vg, fz, dg, fzf_k, dgf_k)
    return min(power * eta / max(v, 1.0), left) - resist


@njit(cache=True)
def _brake(v, k, m, mu0, ks, bmax, crr, vg, fz, dg, fzf_k, dgf_k):
    """Backward: the decelerating force at speed ``v`` (brakes within the grip left, plus drag and
    rolling resistance)."""
    resist, left = _longitudinal(v, k, m, mu0, ks, crr, vg, fz, dg, fzf_k, dgf_k)
    return min(left, m * bmax * G) + resist


SUBSTEPS = 2          # per step of the track: the curvature and the aero factors linear in between
HEUN_ITERATIONS = 2   # corrector passes of each substep: v^2 at its end from the mean of the forces at both ends


@njit(cache=True)
def _advance(v, ds, forward, ka, kb, fa, fb, ga, gb, m, power, eta, mu0, ks, bmax, crr, vg, fz, dg):
    """Speed after a step of ``ds`` from a point (curvature ``ka``, downforce and drag factors ``fa``,
    ``ga``) to the next (``kb``, ``fb``, ``gb``): accelerating (``forward``) or, backwards, braking.
    d(v^2)/ds = 2 F(v) / m by the trapezoidal rule (Heun's predictor, then HEUN_ITERATIONS corrections
    with the force at the substep's end) over SUBSTEPS substeps."""
    h = ds / SUBSTEPS
    for q in range(SUBSTEPS):
        w0, w1 = q / SUBSTEPS, (q + 1) / SUBSTEPS
        k0, k1 = ka + (kb - ka) * w0, ka + (kb - ka) * w1
        f0, f1 = fa + (fb - fa) * w0, fa + (fb - fa) * w1
        g0, g1 = ga + (gb - ga) * w0, ga + (gb - ga) * w1
        if forward:
            a0 = _drive(v, k0, m, power, eta, mu0, ks, crr, vg, fz, dg, f0, g0)
        else:
            a0 = _brake(v, k0, m, mu0, ks, bmax, crr, vg, fz, dg, f0, g0)
        v2 = v * v + 2.0 * a0 / m * h
        for _ in range(HEUN_ITERATIONS):
            v1 = np.sqrt(v2) if v2 > 0.0 else 0.0
            if forward:
                a1 = _drive(v1, k1, m, power, eta, mu0, ks, crr, vg, fz, dg, f1, g1)
            else:
                a1 = _brake(v1, k1, m, mu0, ks, bmax, crr, vg, fz, dg, f1, g1)
            v2 = v * v + (a0 + a1) / m * h
        v = np.sqrt(v2) if v2 > 0.0 else 0.0
    return v


@njit(cache=True)
def _passes(ds, kappa, vlim, m, power, eta, mu0, ks, bmax, crr, vg, fz, dg, fzf, dgf, v_out):
    """The forward (power and grip against resistance) and backward (braking plus resistance) passes
    from the slowest apex, each step by :func:`_advance`: second order in the step, where the forces
    at each step's start alone (Euler) were first order and made the lap 0.16 s long at 2 m.
    ``v_out`` (2, n): the forward and the backward speeds at each point."""
    n = kappa.shape[0]
    start = int(np.argmin(vlim))
    fwd = vlim.copy()
    v = vlim[start]
    for step in range(n - 1):
        i = (start + step) % n
        j = (i + 1) % n
        v = min(_advance(v, ds[i], True, kappa[i], kappa[j], fzf[i], fzf[j], dgf[i], dgf[j], m, power, eta, mu0,
                         ks, bmax, crr, vg, fz, dg), vlim[j])
        fwd[j] = v
    bwd = vlim.copy()
    v = vlim[start]
    for step in range(n - 1):
        j = (start - step) % n
        i = (j - 1) % n
        v = min(_advance(v, ds[i], False, kappa[j], kappa[i], fzf[j], fzf[i], dgf[j], dgf[i], m, power, eta, mu0,
                         ks, bmax, crr, vg, fz, dg), vlim[i])
        bwd[i] = v
    for i in range(n):
        v_out[0, i] = fwd[i]
        v_out[1, i] = bwd[i]


def _step_times(ds, fwd, bwd) -> np.ndarray:
    """The time of each step of the profile min(forward, backward): 2 ds / (v0 + v1), exact for a
    constant force over the step (v^2 linear in distance), and, where the car stops accelerating and
    brakes within a step, each part up to their crossing on its own (a kink inside a step)."""
    v = np.minimum(fwd, bwd)
    f0, f1, b0, b1 = fwd, np.roll(fwd, -1), bwd, np.roll(bwd, -1)
    dt = 2.0 * ds / (v + np.roll(v, -1))
    cross = (f0 < b0) & (f1 > b1)  # accelerating at the step's start, braking at its end
    if cross.any():
        d0, d1 = f0[cross] ** 2 - b0[cross] ** 2, f1[cross] ** 2 - b1[cross] ** 2  # v^2 linear in s
        x = ds[cross] * d0 / (d0 - d1)  # where the two meet
        vx = np.sqrt(f0[cross] ** 2 + (f1[cross] ** 2 - f0[cross] ** 2) * x / ds[cross])
        dt[cross] = 2.0 * x / (f0[cross] + vx) + 2.0 * (ds[cross] - x) / (vx + b1[cross])
    return dt


def lap(track: Track, car: LapCar, downforce_factor=None, drag_factor=None) -> LapResult:
    """One lap; ``downforce_factor`` and ``drag_factor`` (per point) scale the quasi-static aero."""
    n = track.s_m.size
    fzf = np.ones(n) if downforce_factor is None else np.asarray(downforce_factor, float)
    dgf = np.ones(n) if drag_factor is None else np.asarray(drag_factor, float)
    vg, fz, dg = (np.ascontiguousarray(a, dtype=float) for a in (car.speeds_m_s, car.downforce_n, car.drag_n))
    vlim = np.empty(n)
    _corner_limits(track.curvature_1_m, car.mass_kg, car.mu, car.load_sensitivity, vg, fz, dg, fzf, vlim)
    fb = np.empty((2, n))
    _passes(track.ds_m, track.curvature_1_m, vlim, car.mass_kg, car.power_w, car.efficiency, car.mu,
            car.load_sensitivity, car.braking_limit_g, car.rolling_resistance, vg, fz, dg, fzf, dgf, fb)
    v = np.minimum(fb[0], fb[1])
    t = np.concatenate([[0.0], np.cumsum(_step_times(track.ds_m, fb[0], fb[1]))])
    lap_time = float(t[-1])
    ends = [float(np.interp(e, np.append(track.s_m, track.length_m), t)) for e in track.sector_ends_m]
    sectors = tuple(np.diff(np.concatenate([[0.0], ends])))
    f = np.interp(v, vg, fz) * fzf
    d = np.interp(v, vg, dg) * dgf
    return LapResult(track, v, t[:-1], lap_time, sectors, f, d, vlim)


def format_lap_time(t_s: float) -> str:
    m, s = divmod(t_s, 60.0)
    return f"{int(m)}:{s:05.2f}"
