"""Running the time-domain models: inputs, the start from the quasi-static equilibrium, results.

A run starts at the quasi-static equilibrium at the initial speed on the local road height (no
start-up transient), then the compiled RK4 kernel of :mod:`ridecalc.dynamics` advances every
setup of the batch over the same speed trace and road.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ridecalc import quasistatic as qs
from ridecalc.aero import NO_FLOOR
from ridecalc.car import CarBatch
from ridecalc.dynamics import NO, NX_HALF, NX_QUARTER, OUT, integrate
from ridecalc.errors import ConvergenceError
from ridecalc.inputs import Drive


@dataclass
class SimResult:
    """Recorded channels of a batch: ``data`` (B, samples, channels) in SI; ``t``, ``v`` per sample."""

    t_s: np.ndarray
    v_m_s: np.ndarray
    a_m_s2: np.ndarray
    data: np.ndarray
    model: int

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[..., OUT.index(name)]

    @property
    def speed_kph(self) -> np.ndarray:
        return self.v_m_s * 3.6


def initial_state(batch: CarBatch, speed_kph: float, zf0: float, zr0: float) -> np.ndarray:
    res = qs.solve(batch, [speed_kph])
    if not np.all(res.converged):
        raise ConvergenceError(f"no quasi-static equilibrium at the start speed {speed_kph:g} kph")
    x = qs.equilibrium_states(batch, res)[:, 0, :]
    a, b, L = batch.col("A"), batch.col("B"), batch.col("L")
    # the same equilibrium relative to the road under each axle at t = 0
    x[:, 0] += (b * zf0 + a * zr0) / L
    x[:, 1] += (zf0 - zr0) / L
    x[:, 2] += zf0
    x[:, 3] += zr0
    return x


def settle(batch: CarBatch, drv: Drive, x0: np.ndarray, model: int, floor) -> np.ndarray:
    """The rest state of the dynamic model under the inputs at t = 0, from the quasi-static guess.

    It differs from the quasi-static equilibrium only by what the quasi-static model leaves out
    (the inertial pitch of an accelerating start); starting here avoids a start-up transient.
    """
    from scipy.optimize import root

    from ridecalc.dynamics import rhs_one

    fx, fc = floor if floor is not None else NO_FLOOR
    surf = qs.surfaces(batch)
    npos = 4 if model == 0 else 2
    lags = [8, 9] if model == 0 else [4]
    free = list(range(npos)) + lags
    out = x0.copy()
    for b in range(batch.size):
        x = x0[b].copy()
        scale = np.where(np.arange(x.size) < npos, 1e-3, np.maximum(1.0, np.abs(x)))[free]

        def resid(u, b=b, x=x, scale=scale):
            x[free] = u * scale
            dx, _ = rhs_one(model, batch.p, b, batch.dtab, *surf, fx, fc, x, drv.v[0], drv.a[0], drv.z_front[0],
                            drv.z_rear[0], drv.vz_front[0], drv.vz_rear[0])
            return np.concatenate([dx[npos:2 * npos] * 1e-1, dx[lags] / scale[npos:] * 1e-2])

        sol = root(resid, x0[b][free] / scale, method="hybr", options={"xtol": 1e-13})
        if sol.success and np.all(np.isfinite(sol.x)):
            out[b, free] = sol.x * scale
    return out


def run(batch: CarBatch, drv: Drive, output_step_s: float, model: int = 0, floor=None,
        x0: np.ndarray | None = None) -> SimResult:
    """Integrate every setup of ``batch`` over ``drv``; record every ``output_step_s``.

    Without ``x0`` the run starts at rest under the first inputs (see :func:`settle`).
    """
    every = max(1, int(round(output_step_s / drv.h)))
    nsteps = (drv.t.size - 1) // 2
    nrec = nsteps // every + 1
    nb = batch.size
    if x0 is None:
        x0 = initial_state(batch, drv.v[0] * 3.6, drv.z_front[0], drv.z_rear[0])
        x0 = settle(batch, drv, x0, model, floor)
    nx = NX_HALF if model == 0 else NX_QUARTER
    assert x0.shape == (nb, nx)
    out = np.zeros((nb, nrec, NO))
    fx, fc = floor if floor is not None else NO_FLOOR
    integrate(model, batch.p, batch.dtab, *qs.surfaces(batch), fx, fc, np.ascontiguousarray(x0), drv.h,
              drv.v, drv.a, drv.z_front, drv.z_rear, drv.vz_front, drv.vz_rear,
              every, out)
    idx = 2 * every * np.arange(nrec)
    return SimResult(drv.t[idx], drv.v[idx], drv.a[idx], out, model)
