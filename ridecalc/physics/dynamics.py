"""Time-domain models: the pitch-plane half car and the article's quarter car, and their integrator.

Half car states (per setup): 0 body heave z [m, up, from the static rest position], 1 pitch theta
[rad, nose up], 2 front axle heave, 3 rear axle heave, 4-7 their velocities, 8-9 the lagged front
and rear axle downforce [N] (the article's "magic block": tau dF/dt = F_qs - F). Body points at
the axles move by z + a theta (front) and z - b theta (rear). Quarter car states: 0 sprung
heave, 1 unsprung heave, 2-3 velocities, 4 lagged floor downforce. :mod:`ridecalc.physics.models`
holds these layouts (positions, lags, mode names) for the code that starts, linearises and names.

The element laws are those of :mod:`ridecalc.physics.elements` through :mod:`ridecalc.physics.forces`; the
integrator is classical RK4 with a fixed step, compiled, looping over every setup of a batch with
the same inputs (speed trace, road).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ridecalc.physics.aero import eval_floor
from ridecalc.physics.car import FRONT, REAR
from ridecalc.physics.elements import G, damper_force, plank_force, tyre_force
from ridecalc.physics.forces import axle_loads, wheel_force
from ridecalc.physics.models import HALF, QUARTER

_HALF_CODE = HALF.code  # a module-level int: a constant in the compiled code

# state indices by name (physics.models holds the layouts)
(X_Z, X_TH, X_ZU_F, X_ZU_R, X_VZ, X_VTH, X_VZU_F, X_VZU_R, X_LAG_F, X_LAG_R) = (HALF.index(n) for n in HALF.states)
(Q_Z, Q_ZU, Q_VZ, Q_VZU, Q_LAG) = (QUARTER.index(n) for n in QUARTER.states)

# the inputs of one right-hand-side evaluation (a drive's channels at one instant), by name:
# speed [m/s], longitudinal acceleration [m/s^2], road height and its rate under each axle [m, m/s]
INPUTS = ("v", "acc", "z_front", "z_rear", "vz_front", "vz_rear")
NU = len(INPUTS)
U_V, U_ACC, U_ZF, U_ZR, U_VZF, U_VZR = range(NU)  # in the order of INPUTS


class DriveArrays(NamedTuple):
    """Drives as the integrator reads them: one row per drive, sampled at every half step."""

    v: np.ndarray
    acc: np.ndarray
    z_front: np.ndarray
    z_rear: np.ndarray
    vz_front: np.ndarray
    vz_rear: np.ndarray


# recorded channels (the quarter car writes its one ride height as frh and rrh), in the order of
# the names unpacked below
OUT = ("frh", "rrh", "pitch", "aero_f", "aero_r", "accel", "w_f", "w_r", "dr_f", "dr_r", "tyre_f", "tyre_r",
       "plank", "drag", "z", "zu_f", "zu_r", "accel_seat")
NO = len(OUT)
CH = {name: i for i, name in enumerate(OUT)}  # channel -> its row of ``rec`` and of a result's data
(_R_FRH, _R_RRH, _R_PITCH, _R_AERO_F, _R_AERO_R, _R_ACCEL, _R_W_F, _R_W_R, _R_DR_F, _R_DR_R, _R_TYRE_F, _R_TYRE_R,
 _R_PLANK, _R_DRAG, _R_Z, _R_ZU_F, _R_ZU_R, _R_ACCEL_SEAT) = range(NO)


@njit(cache=True, error_model="numpy")
def _lag_tau(body, v):
    """The aero lag's time constant at speed ``v`` (a time constant, or convective lengths); 0: no lag."""
    if body.lag_time > 0.0:
        return body.lag_time
    return body.lag_length / max(v, 1.0)


@njit(cache=True, inline="always", error_model="numpy")
def _corner(c, dtab, w, vw, zr, vzr, zu, vu, v):
    """Axle suspension force on the body (up) and tyre force on the axle (up) [N, both wheels] of
    corner ``c`` (its record and motion-ratio table) at wheel travel ``w`` and its rate ``vw``,
    road height ``zr`` and rate ``vzr``, axle height ``zu`` and rate ``vu``, speed ``v``; and the
    tyre's deflection."""
    fw, _, s, _ = wheel_force(c, dtab, w)
    d = c.damper
    fd = damper_force(s * vw, d.c_bump, d.c_rebound, d.knee, d.c_bump_high, d.c_rebound_high, d.mult) * s
    t = c.third
    if t.mr > 0.0 and t.damper_mult > 0.0:  # a heave damper on the third element's travel w / mr: half per wheel
        fd += 0.5 * damper_force(vw / t.mr, t.damper_c_bump, t.damper_c_rebound, t.damper_knee, t.damper_c_bump_high,
                                 t.damper_c_rebound_high, t.damper_mult) / t.mr
    dr = c.dr_static + zr - zu
    ty = c.tyre
    ft = tyre_force(dr, v, ty.k0, ty.t2, ty.t3, ty.t7, ty.t8)
    if ft > 0.0:
        ft = max(ft + ty.c * (vzr - vu), 0.0)
    return 2.0 * (fw + fd), 2.0 * ft, dr


@njit(cache=True, inline="always", error_model="numpy")
def rhs_half(car, b, x, u, dx, rec):
    """Right-hand side of the half car for setup ``b`` under inputs ``u``; ``rec`` receives the
    recorded channels."""
    body = car.body[b]
    cf = car.corner[b, 0]
    cr = car.corner[b, 1]
    v = u[U_V]
    zr_f = u[U_ZF]
    zr_r = u[U_ZR]
    vzr_f = u[U_VZF]
    vzr_r = u[U_VZR]
    a = body.a
    bb = body.b
    zbf = x[X_Z] + a * x[X_TH]
    zbr = x[X_Z] - bb * x[X_TH]
    vbf = x[X_VZ] + a * x[X_VTH]
    vbr = x[X_VZ] - bb * x[X_VTH]
    w_f = cf.w_static + x[X_ZU_F] - zbf
    w_r = cr.w_static + x[X_ZU_R] - zbr
    fs_f, ft_f, dr_f = _corner(cf, car.dtab[b, FRONT], w_f, x[X_VZU_F] - vbf, zr_f, vzr_f, x[X_ZU_F], x[X_VZU_F], v)
    fs_r, ft_r, dr_r = _corner(cr, car.dtab[b, REAR], w_r, x[X_VZU_R] - vbr, zr_r, vzr_r, x[X_ZU_R], x[X_VZU_R], v)
    rh_f = cf.rh_static + zbf - zr_f
    rh_r = cr.rh_static + zbr - zr_r
    pl_f, _ = plank_force(rh_f, vbf - vzr_f, body.k_plank, body.c_plank)
    pl_r, _ = plank_force(rh_r, vbr - vzr_r, body.k_plank, body.c_plank)
    f_qs, r_qs, drag = axle_loads(car, b, rh_f, rh_r, v)
    tau = _lag_tau(body, v)
    if tau > 0.0:
        af = x[X_LAG_F]
        ar = x[X_LAG_R]
        dx[X_LAG_F] = (f_qs - af) / tau
        dx[X_LAG_R] = (r_qs - ar) / tau
    else:
        af = f_qs
        ar = r_qs
        dx[X_LAG_F] = 0.0
        dx[X_LAG_R] = 0.0
    ms = body.m_sprung
    fz = fs_f + fs_r + pl_f + pl_r - af - ar - ms * G
    my = a * (fs_f + pl_f - af) - bb * (fs_r + pl_r - ar) + drag * body.h_drag + body.m_total * u[U_ACC] * body.h_cg
    dx[X_Z] = x[X_VZ]
    dx[X_TH] = x[X_VTH]
    dx[X_ZU_F] = x[X_VZU_F]
    dx[X_ZU_R] = x[X_VZU_R]
    dx[X_VZ] = fz / ms
    dx[X_VTH] = my / body.i_pitch
    dx[X_VZU_F] = (ft_f - fs_f - 2.0 * cf.m_unsprung * G) / (2.0 * cf.m_unsprung)
    dx[X_VZU_R] = (ft_r - fs_r - 2.0 * cr.m_unsprung * G) / (2.0 * cr.m_unsprung)
    rec[_R_FRH] = rh_f
    rec[_R_RRH] = rh_r
    rec[_R_PITCH] = x[X_TH]
    rec[_R_AERO_F] = af
    rec[_R_AERO_R] = ar
    rec[_R_ACCEL] = dx[X_VZ] / G
    rec[_R_W_F] = w_f
    rec[_R_W_R] = w_r
    rec[_R_DR_F] = dr_f
    rec[_R_DR_R] = dr_r
    rec[_R_TYRE_F] = ft_f
    rec[_R_TYRE_R] = ft_r
    rec[_R_PLANK] = pl_f + pl_r
    rec[_R_DRAG] = drag
    rec[_R_Z] = x[X_Z]
    rec[_R_ZU_F] = x[X_ZU_F]
    rec[_R_ZU_R] = x[X_ZU_R]
    rec[_R_ACCEL_SEAT] = (dx[X_VZ] + body.seat * dx[X_VTH]) / G


@njit(cache=True, inline="always", error_model="numpy")
def rhs_quarter(car, b, x, u, dx, rec):
    """Quarter car: sprung mass on one corner; upper downforce q*CzS_upper, floor q*CzS(RH) lagged."""
    body = car.body[b]
    c = car.corner[b, 0]
    v = u[U_V]
    zr = u[U_ZF]
    vzr = u[U_VZF]
    w = c.w_static + x[Q_ZU] - x[Q_Z]
    fs, ft, dr = _corner(c, car.dtab[b, FRONT], w, x[Q_VZU] - x[Q_VZ], zr, vzr, x[Q_ZU], x[Q_VZU], v)
    fs *= 0.5  # _corner returns two wheels
    ft *= 0.5
    rh = c.rh_static + x[Q_Z] - zr
    q = 0.5 * body.rho * v * v
    cz, _ = eval_floor(car.floor_rh, car.floor_c, rh * 1e3)
    f_qs = q * cz * body.czs_scale
    tau = _lag_tau(body, v)
    if tau > 0.0:
        ff = x[Q_LAG]
        dx[Q_LAG] = (f_qs - ff) / tau
    else:
        ff = f_qs
        dx[Q_LAG] = 0.0
    pl, _ = plank_force(rh, x[Q_VZ] - vzr, body.k_plank, body.c_plank)
    up = q * body.upper_czs
    ms = body.m_sprung
    mu = c.m_unsprung
    dx[Q_Z] = x[Q_VZ]
    dx[Q_ZU] = x[Q_VZU]
    dx[Q_VZ] = (fs + pl - up - ff - ms * G) / ms
    dx[Q_VZU] = (ft - fs - mu * G) / mu
    rec[_R_FRH] = rh
    rec[_R_RRH] = rh
    rec[_R_PITCH] = 0.0
    rec[_R_AERO_F] = ff + up
    rec[_R_AERO_R] = 0.0
    rec[_R_ACCEL] = dx[Q_VZ] / G
    rec[_R_W_F] = w
    rec[_R_W_R] = w
    rec[_R_DR_F] = dr
    rec[_R_DR_R] = dr
    rec[_R_TYRE_F] = ft
    rec[_R_TYRE_R] = ft
    rec[_R_PLANK] = pl
    rec[_R_DRAG] = 0.0
    rec[_R_Z] = x[Q_Z]
    rec[_R_ZU_F] = x[Q_ZU]
    rec[_R_ZU_R] = x[Q_ZU]
    rec[_R_ACCEL_SEAT] = dx[Q_VZ] / G


@njit(cache=True, error_model="numpy")
def rhs(car, b, x, u, dx, rec):
    """The batch's model's right-hand side for setup ``b`` at state ``x`` under the inputs ``u`` (a
    tuple in the order of INPUTS) into ``dx``, its recorded channels into ``rec``: what every
    kernel that evaluates the dynamics calls (the integrator, the linearisation, the start)."""
    if car.model == _HALF_CODE:
        rhs_half(car, b, x, u, dx, rec)
    else:
        rhs_quarter(car, b, x, u, dx, rec)


@njit(cache=True, error_model="numpy")
def _inputs_at(drv, r, i):
    """The inputs of drive ``r`` at half-step sample ``i`` (a tuple: values, not memory)."""
    return (drv.v[r, i], drv.acc[r, i], drv.z_front[r, i], drv.z_rear[r, i], drv.vz_front[r, i], drv.vz_rear[r, i])


@njit(cache=True, parallel=True, error_model="numpy")
def integrate(car, drv, x0, h, setup_of, road_of, every, out):
    """RK4 with step ``h`` over the drives ``drv`` (a DriveArrays, sampled at every half step).
    Run ``m`` is setup ``setup_of[m]`` on drive ``road_of[m]``, from state ``x0[m]``; records every
    ``every`` steps into ``out[m]``."""
    nm = x0.shape[0]
    nx = x0.shape[1]
    nsteps = (drv.v.shape[1] - 1) // 2
    for m_ in prange(nm):
        b = setup_of[m_]
        r = road_of[m_]
        x = x0[m_].copy()
        k = np.empty((4, nx))  # the four stages' slopes
        xt = np.empty(nx)
        rec = np.empty(out.shape[1])
        j = 0
        for n in range(nsteps + 1):
            i0 = 2 * n
            # one call site of the (inlined) right-hand side for the four stages keeps the
            # compiled kernel small: stage s at x + c_s h k_(s-1), inputs at the half step (s+1)//2
            for st in range(4):
                if st == 0:
                    for m in range(nx):
                        xt[m] = x[m]
                else:
                    c = 0.5 if st < 3 else 1.0
                    for m in range(nx):
                        xt[m] = x[m] + c * h * k[st - 1, m]
                rhs(car, b, xt, _inputs_at(drv, r, i0 + (st + 1) // 2), k[st], rec)
                if st == 0:
                    if n % every == 0:
                        out[m_, :, j] = rec
                        j += 1
                    if n == nsteps:
                        break
            if n == nsteps:
                break
            for m in range(nx):
                x[m] += h / 6.0 * (k[0, m] + 2.0 * k[1, m] + 2.0 * k[2, m] + k[3, m])


@njit(cache=True, error_model="numpy")
def rhs_one(car, b, x, u):
    """One right-hand-side evaluation of setup ``b`` at state ``x`` under inputs ``u`` (``INPUTS``
    names them): for scipy cross-checks and the tests."""
    dx = np.empty(x.shape[0])
    rec = np.empty(NO)
    rhs(car, b, x, (u[U_V], u[U_ACC], u[U_ZF], u[U_ZR], u[U_VZF], u[U_VZR]), dx, rec)
    return dx, rec


def inputs(v=0.0, acc=0.0, z_front=0.0, z_rear=0.0, vz_front=0.0, vz_rear=0.0) -> np.ndarray:
    """An input vector for :func:`rhs_one` by name (SI)."""
    return np.array([v, acc, z_front, z_rear, vz_front, vz_rear], dtype=np.float64)
