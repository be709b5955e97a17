"""Time-domain models: the pitch-plane half car and the article's quarter car, and their integrator.

Half car states (per setup): 0 body heave z [m, up, from the static rest position], 1 pitch theta
[rad, nose up], 2 front axle heave, 3 rear axle heave, 4-7 their velocities, 8-9 the lagged front
and rear axle downforce [N] (the article's "magic block": tau dF/dt = F_qs - F). Body points at
the axles move by z + a theta (front) and z - b theta (rear). Quarter car states: 0 sprung
heave, 1 unsprung heave, 2-3 velocities, 4 lagged floor downforce. :mod:`ridecalc.physics.models`
holds these layouts (positions, lags, mode names) for the code that starts, linearises and names.

Devices (the paper's next step). An inerter between an axle and the body (beside the springs, and
a heave inerter on the third element) adds inertance to the mass matrix: with ``w`` an axle's wheel
travel, its force on the body is ``F = B w'' + E w'^2`` (B the axle's inertance seen at the wheel,
E from a travel-dependent motion ratio). The accelerations without the inerters, ``y = M0^-1 f``,
are corrected by the two axle forces, found from a 2 x 2 system: ``(1 + B S) F = B (g' y) + E w'^2``
with ``S = g' M0^-1 g`` (Woodbury's identity on ``M0 + sum B g g'``): scalars, no allocation; B is
the record's constant where the motion ratio is, else read at the current travel. A tuned mass
damper (its travel ``r`` relative to the body point it hangs from, and its rate, after the lag
states) is part of the sprung mass: the body that moves on its own is the sprung mass less the
damper's, so the body's 2 x 2 mass matrix about the sprung centre of gravity has the off-diagonal
``-m x``; at rest its spring carries its weight and nothing else changes. Without them the right-hand side is the one it always was.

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
from ridecalc.physics.elements import G, damper_force, motion_ratio_map, plank_force, tyre_force
from ridecalc.physics.forces import axle_loads, wheel_force
from ridecalc.physics.models import HALF, QUARTER

_HALF_CODE = HALF.code  # a module-level int: a constant in the compiled code

# state indices by name (physics.models holds the layouts)
(X_Z, X_TH, X_ZU_F, X_ZU_R, X_VZ, X_VTH, X_VZU_F, X_VZU_R, X_LAG_F, X_LAG_R) = (HALF.index(n) for n in HALF.states)
(Q_Z, Q_ZU, Q_VZ, Q_VZU, Q_LAG) = (QUARTER.index(n) for n in QUARTER.states)
# a mass damper's travel and rate, after the lag states
X_MD, X_VMD = (HALF.with_mass_damper().index(n) for n in ("mass damper", "mass damper rate"))
Q_MD, Q_VMD = (QUARTER.with_mass_damper().index(n) for n in ("mass damper", "mass damper rate"))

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


# recorded channels (the quarter car writes its one ride height as frh and rrh; md_travel is a
# mass damper's travel relative to the body, up, 0 without one), in the order of the names unpacked below
OUT = ("frh", "rrh", "pitch", "aero_f", "aero_r", "accel", "w_f", "w_r", "dr_f", "dr_r", "tyre_f", "tyre_r",
       "plank", "drag", "z", "zu_f", "zu_r", "accel_seat", "md_travel")
NO = len(OUT)
CH = {name: i for i, name in enumerate(OUT)}  # channel -> its row of ``rec`` and of a result's data
(_R_FRH, _R_RRH, _R_PITCH, _R_AERO_F, _R_AERO_R, _R_ACCEL, _R_W_F, _R_W_R, _R_DR_F, _R_DR_R, _R_TYRE_F, _R_TYRE_R,
 _R_PLANK, _R_DRAG, _R_Z, _R_ZU_F, _R_ZU_R, _R_ACCEL_SEAT, _R_MD_TRAVEL) = range(NO)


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
    if c.inerter_c > 0.0:  # the inerter's parasitic damping, at the spring
        fd += c.inerter_c * s * vw * s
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


@njit(cache=True, error_model="numpy")
def _inertance(c, dtab, w, vw):
    """An axle's inertance seen at the wheel travel [kg, both wheels] and its inerters' force from
    the motion ratio's change with travel [N]: the record's constant where the ratio is constant;
    else the inerter beside each spring at the spring's ratio at travel ``w``, with the heave
    inerter at the third element's ratio."""
    if c.inerter_tabled == 0.0:
        return c.inerter_wheel, 0.0
    _, s, ds = motion_ratio_map(w, dtab)
    bw = 2.0 * c.inerter * s * s
    e = 2.0 * c.inerter * s * ds * vw * vw
    t = c.third
    if t.mr > 0.0 and t.inerter > 0.0:
        bw += t.inerter / (t.mr * t.mr)
    return bw, e


@njit(cache=True, error_model="numpy")
def _inerter_forces(bf, ef, hf, br, er, hr, s11, s12, s22):
    """The front and rear inerter forces [N] from (1 + B S) F = B h + E: ``h`` the axles' relative
    accelerations without them, ``S`` the relative accelerations per unit force."""
    a11 = 1.0 + bf * s11
    a12 = bf * s12
    a21 = br * s12
    a22 = 1.0 + br * s22
    r1 = bf * hf + ef
    r2 = br * hr + er
    det = a11 * a22 - a12 * a21
    return (r1 * a22 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det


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
    mu_f = 2.0 * cf.m_unsprung
    mu_r = 2.0 * cr.m_unsprung
    md = body.md_mass
    xd = body.md_x
    if md > 0.0:
        # the damper pulls on the body with its spring and damper (its weight is in fz's ms G); the
        # body alone is ms - md with the first moment -md xd about the sprung CG
        qd = body.md_k * x[X_MD] + body.md_c * x[X_VMD]
        fz += qd
        my += xd * qd
        m11 = ms - md
        m12 = -md * xd
        m22 = body.i_pitch - md * xd * xd
        det = m11 * m22 - m12 * m12
        i11 = m22 / det
        i12 = -m12 / det
        i22 = m11 / det
        az = i11 * fz + i12 * my
        ath = i12 * fz + i22 * my
    else:
        i11 = 1.0 / ms
        i12 = 0.0
        i22 = 1.0 / body.i_pitch
        az = fz / ms
        ath = my / body.i_pitch
        qd = 0.0
    auf = (ft_f - fs_f - mu_f * G) / mu_f
    aur = (ft_r - fs_r - mu_r * G) / mu_r
    if cf.inerter_wheel > 0.0 or cr.inerter_wheel > 0.0:
        vwf = x[X_VZU_F] - vbf
        vwr = x[X_VZU_R] - vbr
        bf, ef = _inertance(cf, car.dtab[b, FRONT], w_f, vwf)
        br, er = _inertance(cr, car.dtab[b, REAR], w_r, vwr)
        # g_f = (-1, -a, 1, 0), g_r = (-1, b, 0, 1) on (z, theta, front axle, rear axle)
        s11 = i11 + 2.0 * a * i12 + a * a * i22 + 1.0 / mu_f
        s22 = i11 - 2.0 * bb * i12 + bb * bb * i22 + 1.0 / mu_r
        s12 = i11 + (a - bb) * i12 - a * bb * i22
        ff_, fr_ = _inerter_forces(bf, ef, auf - az - a * ath, br, er, aur - az + bb * ath, s11, s12, s22)
        gz = -ff_ - fr_
        gth = -a * ff_ + bb * fr_
        az -= i11 * gz + i12 * gth
        ath -= i12 * gz + i22 * gth
        auf -= ff_ / mu_f
        aur -= fr_ / mu_r
    dx[X_VZ] = az
    dx[X_VTH] = ath
    dx[X_VZU_F] = auf
    dx[X_VZU_R] = aur
    if x.shape[0] > X_MD:  # a batch with mass dampers: the damper's travel relative to its body point
        if md > 0.0:
            dx[X_MD] = x[X_VMD]
            dx[X_VMD] = -qd / md - az - xd * ath
        else:  # none on this setup: inert states that stay at rest
            dx[X_MD] = -x[X_MD]
            dx[X_VMD] = -x[X_VMD]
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
    rec[_R_MD_TRAVEL] = x[X_MD] if x.shape[0] > X_MD else 0.0  # the mass damper's travel on the body [m]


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
    md = body.md_mass
    if md > 0.0:  # the damper's pull on the body; the body alone is ms - md
        qd = body.md_k * x[Q_MD] + body.md_c * x[Q_VMD]
        mb = ms - md
        az = (fs + pl - up - ff - ms * G + qd) / mb
    else:
        qd = 0.0
        mb = ms
        az = (fs + pl - up - ff - ms * G) / ms
    au = (ft - fs - mu * G) / mu
    if c.inerter_wheel > 0.0:
        bw, e = _inertance(c, car.dtab[b, FRONT], w, x[Q_VZU] - x[Q_VZ])
        bw *= 0.5  # _inertance counts two wheels
        e *= 0.5
        fi = (bw * (au - az) + e) / (1.0 + bw * (1.0 / mb + 1.0 / mu))
        az += fi / mb
        au -= fi / mu
    dx[Q_VZ] = az
    dx[Q_VZU] = au
    if x.shape[0] > Q_MD:
        if md > 0.0:
            dx[Q_MD] = x[Q_VMD]
            dx[Q_VMD] = -qd / md - az
        else:
            dx[Q_MD] = -x[Q_MD]
            dx[Q_VMD] = -x[Q_VMD]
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
    rec[_R_MD_TRAVEL] = x[Q_MD] if x.shape[0] > Q_MD else 0.0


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
