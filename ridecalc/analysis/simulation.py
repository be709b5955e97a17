"""Running the time-domain models: inputs, the start from the quasi-static equilibrium, results.

A run starts at the quasi-static equilibrium at the initial speed on the local road height (no
start-up transient), then the compiled RK4 kernel of :mod:`ridecalc.physics.dynamics` advances every
setup of the batch over the same speed trace and road.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ridecalc.analysis import quasistatic as qs
from ridecalc.physics.car import CarBatch
from ridecalc.physics.dynamics import CH, NO, Q_Z, Q_ZU, X_TH, X_Z, X_ZU_F, X_ZU_R, DriveArrays, integrate, rhs
from ridecalc.physics.models import Layout
from ridecalc.errors import ConvergenceError


@dataclass
class SimResult:
    """Recorded channels of a batch: ``data`` (runs, channels, samples) in SI, each channel's
    samples contiguous; ``t``, ``v`` per sample."""

    t_s: np.ndarray
    v_m_s: np.ndarray
    a_m_s2: np.ndarray
    data: np.ndarray
    model: Layout

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, CH[name], :]

    @property
    def speed_kph(self) -> np.ndarray:
        return self.v_m_s * 3.6


# a Drive's channels in the order of the kernels' inputs (dynamics.INPUTS, DriveArrays)
DRIVE_CHANNELS = ("v", "a", "z_front", "z_rear", "vz_front", "vz_rear")
SETTLE_TOL = 1e-9  # scaled residual of a start at rest: accelerations [0.1 m/s^2], lag rates
SETTLE_ITER = 30   # Newton iterations at most
LINE_SEARCH = 20   # halvings of a step that would raise the residual


def initial_state(batch: CarBatch, speed_kph: float, zf0, zr0, setup_of=None) -> np.ndarray:
    """Quasi-static rest state at ``speed_kph`` of each run (setup ``setup_of[m]``, default every
    setup once) on the road heights ``zf0``, ``zr0`` under its axles at t = 0 (the quarter car's
    one corner stands on ``zf0``)."""
    res = qs.solve_model(batch, [speed_kph])
    if not np.all(res.converged):
        raise ConvergenceError(f"no quasi-static equilibrium at the start speed {speed_kph:g} kph")
    sel = np.arange(batch.size) if setup_of is None else np.asarray(setup_of)
    x = res.states(batch)[sel, 0, :]
    zf0 = np.broadcast_to(np.asarray(zf0, float), sel.shape)
    zr0 = np.broadcast_to(np.asarray(zr0, float), sel.shape)
    # the same equilibrium relative to the road under each axle at t = 0
    if batch.model.half:
        a, b, L = batch.col("a")[sel], batch.col("b")[sel], batch.col("wheelbase")[sel]
        x[:, X_Z] += (b * zf0 + a * zr0) / L
        x[:, X_TH] += (zf0 - zr0) / L
        x[:, X_ZU_F] += zf0
        x[:, X_ZU_R] += zr0
    else:
        x[:, [Q_Z, Q_ZU]] += zf0[:, None]
    return x


def settle(batch: CarBatch, drv, x0: np.ndarray, runs=None) -> np.ndarray:
    """The rest state of the dynamic model under the inputs at t = 0, from the quasi-static guess.

    It differs from the quasi-static equilibrium only by what the quasi-static model leaves out
    (the inertial pitch of an accelerating start); starting here avoids a start-up transient.
    ``drv`` is one :class:`Drive` or a list of them; ``runs`` (see :func:`run`) pairs setups and roads.
    A run whose rest state is not found to SETTLE_TOL starts from its guess.
    """
    drives, setup_of, road_of = _runs(drv, runs, batch.size)
    u0 = np.array([[getattr(d, k)[0] for k in DRIVE_CHANNELS] for d in drives])
    lay = batch.model
    free = np.array(list(range(lay.n_positions)) + lay.lag_states, np.int64)
    out = np.ascontiguousarray(x0, dtype=np.float64).copy()
    settle_runs(batch.arrays, setup_of, np.ascontiguousarray(u0[road_of]), free, lay.n_positions, SETTLE_TOL, out)
    return out


@njit(cache=True, error_model="numpy")
def _settle_residual(car, b, x, u, free, scale, npos, w, r, dx, rec):
    """The scaled rest residual at scaled free states ``w`` (into ``r``): the accelerations of the
    positions [0.1 m/s^2] and the lag states' rates, relative to their size."""
    for i in range(free.shape[0]):
        x[free[i]] = w[i] * scale[i]
    rhs(car, b, x, u, dx, rec)
    for i in range(free.shape[0]):
        if i < npos:
            r[i] = dx[npos + i] * 1e-1
        else:
            r[i] = dx[free[i]] / scale[i] * 1e-2
    worst = 0.0
    for i in range(free.shape[0]):
        worst = max(worst, abs(r[i]))
    return worst


@njit(cache=True, error_model="numpy")
def _solve_in_place(a, y):
    """``y`` becomes the solution of ``a z = y`` (Gaussian elimination, partial pivoting; ``a`` is
    overwritten); an equation whose row is all zero is taken as ``z_i = 0`` when its right-hand side is
    zero too (a lag state that does not lag). False if the system has no unique finite solution."""
    n = y.shape[0]
    for i in range(n):
        empty = True
        for j in range(n):
            if a[i, j] != 0.0:
                empty = False
        if empty and y[i] == 0.0:
            a[i, i] = 1.0
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(a[i, c]) > abs(a[p, c]):
                p = i
        if not (abs(a[p, c]) > 0.0 and np.isfinite(a[p, c])):
            return False
        if p != c:
            for j in range(n):
                a[c, j], a[p, j] = a[p, j], a[c, j]
            y[c], y[p] = y[p], y[c]
        for i in range(c + 1, n):
            f = a[i, c] / a[c, c]
            for j in range(c, n):
                a[i, j] -= f * a[c, j]
            y[i] -= f * y[c]
    for c in range(n - 1, -1, -1):
        acc = y[c]
        for j in range(c + 1, n):
            acc -= a[c, j] * y[j]
        y[c] = acc / a[c, c]
    return np.all(np.isfinite(y))


@njit(cache=True, error_model="numpy")
def settle_runs(car, setup_of, u0, free, npos, tol, x):
    """Newton (central-difference Jacobian, steps halved while they raise the residual) on the
    free states (positions and lags) of every run ``m`` (setup ``setup_of[m]``, inputs ``u0[m]``)
    from ``x[m]``, to zero accelerations and lag rates; a run that does not get below ``tol`` keeps
    its ``x[m]``."""
    nm, nx = x.shape
    nf = free.shape[0]
    dx = np.empty(nx)
    rec = np.empty(NO)
    r = np.empty(nf)
    rp = np.empty(nf)
    jac = np.empty((nf, nf))
    for m in range(nm):
        b = setup_of[m]
        u = (u0[m, 0], u0[m, 1], u0[m, 2], u0[m, 3], u0[m, 4], u0[m, 5])
        xm = x[m].copy()
        scale = np.empty(nf)
        w = np.empty(nf)
        for i in range(nf):
            scale[i] = 1e-3 if i < npos else max(1.0, abs(xm[free[i]]))
            w[i] = xm[free[i]] / scale[i]
        worst = _settle_residual(car, b, xm, u, free, scale, npos, w, r, dx, rec)
        for _ in range(SETTLE_ITER):
            if worst < tol * 1e-3:
                break
            for j in range(nf):
                wj = w[j]
                h = 1e-4 * max(1.0, abs(wj))
                w[j] = wj + h
                _settle_residual(car, b, xm, u, free, scale, npos, w, rp, dx, rec)
                for i in range(nf):
                    jac[i, j] = rp[i]
                w[j] = wj - h
                _settle_residual(car, b, xm, u, free, scale, npos, w, rp, dx, rec)
                for i in range(nf):
                    jac[i, j] = (jac[i, j] - rp[i]) / (2.0 * h)
                w[j] = wj
            _settle_residual(car, b, xm, u, free, scale, npos, w, r, dx, rec)
            step = -r
            if not _solve_in_place(jac, step):
                break
            trial = worst
            lam = 1.0
            for _ in range(LINE_SEARCH):
                trial = _settle_residual(car, b, xm, u, free, scale, npos, w + lam * step, rp, dx, rec)
                if trial < worst:
                    break
                lam *= 0.5
            if not trial < worst:
                break
            w += lam * step
            worst = _settle_residual(car, b, xm, u, free, scale, npos, w, r, dx, rec)
        if worst < tol:
            for i in range(nf):
                x[m, free[i]] = w[i] * scale[i]


def _runs(drv, runs, n):
    drives = list(drv) if isinstance(drv, (list, tuple)) else [drv]
    if runs is None:
        return drives, np.arange(n, dtype=np.int64), np.zeros(n, np.int64)
    setup_of, road_of = (np.asarray(x, np.int64) for x in runs)
    return drives, setup_of, road_of


def run(batch: CarBatch, drv, output_step_s: float, x0: np.ndarray | None = None, runs=None) -> SimResult:
    """Integrate setups of ``batch`` over ``drv``; record every ``output_step_s``.

    ``drv`` is one :class:`Drive` for the whole batch, or a list of drives of one length and step
    (their speed traces and roads may differ; ``t_s`` and ``v_m_s`` of the result are the first
    drive's); ``runs = (setup_of, road_of)`` lists the runs, run ``m`` being setup ``setup_of[m]``
    on ``drv[road_of[m]]`` (default: every setup once, on the first drive).
    Without ``x0`` (one row per run) each run starts at rest under its first inputs (see :func:`settle`).
    """
    drives, setup_of, road_of = _runs(drv, runs, batch.size)
    d0 = drives[0]
    every = max(1, int(round(output_step_s / d0.h)))
    nsteps = (d0.t.size - 1) // 2
    nrec = nsteps // every + 1
    nm = setup_of.size
    if x0 is None:
        zf0 = np.array([d.z_front[0] for d in drives])[road_of]
        zr0 = np.array([d.z_rear[0] for d in drives])[road_of]
        x0 = initial_state(batch, d0.v[0] * 3.6, zf0, zr0, setup_of)
        x0 = settle(batch, drives, x0, (setup_of, road_of))
    assert x0.shape == (nm, batch.model.n_states)
    out = np.zeros((nm, NO, nrec))
    arrays = DriveArrays(*(np.ascontiguousarray(np.stack([getattr(d, k) for d in drives]))
                           for k in DRIVE_CHANNELS))
    integrate(batch.arrays, arrays, np.ascontiguousarray(x0), d0.h, setup_of, road_of, every, out)
    idx = 2 * every * np.arange(nrec)
    return SimResult(d0.t[idx], d0.v[idx], d0.a[idx], out, batch.model)
