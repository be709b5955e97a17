"""Running the time-domain models: inputs, the start from the quasi-static equilibrium, results.

A run starts at the quasi-static equilibrium at the initial speed on the local road height (no
start-up transient), then the compiled RK4 kernel of :mod:`ridecalc.physics.dynamics` advances every
setup of the batch over the same speed trace and road.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ridecalc.analysis import quasistatic as qs
from ridecalc.physics.car import CarBatch
from ridecalc.physics.dynamics import CH, NO, Q_Z, Q_ZU, X_TH, X_Z, X_ZU_F, X_ZU_R, DriveArrays, inputs, integrate
from ridecalc.physics.models import HALF, Layout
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


SETTLE_TOL = 1e-9  # scaled residual of a start at rest: accelerations [0.1 m/s^2], lag rates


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
    if batch.model is HALF:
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
    """
    from scipy.optimize import root

    from ridecalc.physics.dynamics import rhs_one

    drives, setup_of, road_of = _runs(drv, runs, batch.size)
    car = batch.arrays
    npos, lags = batch.model.n_positions, batch.model.lag_states
    free = list(range(npos)) + lags
    out = x0.copy()
    for m in range(setup_of.size):
        b = int(setup_of[m])
        d = drives[road_of[m]]
        u = inputs(d.v[0], d.a[0], d.z_front[0], d.z_rear[0], d.vz_front[0], d.vz_rear[0])
        x = x0[m].copy()
        scale = np.where(np.arange(x.size) < npos, 1e-3, np.maximum(1.0, np.abs(x)))[free]

        def resid(w, b=b, x=x, scale=scale, u=u):
            x[free] = w * scale
            dx, _ = rhs_one(car, b, x, u)
            return np.concatenate([dx[npos:2 * npos] * 1e-1, dx[lags] / scale[npos:] * 1e-2])

        sol = root(resid, x0[m][free] / scale, method="hybr", options={"xtol": 1e-13})
        # judged by its residual: hybr may stop short of its (strict) step tolerance at a point
        # that is already at rest to round-off, and that must not depend on round-off
        if np.all(np.isfinite(sol.x)) and np.abs(resid(sol.x)).max() < SETTLE_TOL:
            out[m, free] = sol.x * scale
    return out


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
                           for k in ("v", "a", "z_front", "z_rear", "vz_front", "vz_rear")))
    integrate(batch.arrays, arrays, np.ascontiguousarray(x0), d0.h, setup_of, road_of, every, out)
    idx = 2 * every * np.arange(nrec)
    return SimResult(d0.t[idx], d0.v[idx], d0.a[idx], out, batch.model)
