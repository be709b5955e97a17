"""Quasi-static four-DOF model (paper Section 2.1, Eqs. 2-19): ride heights, loads and aero vs speed.

Straight line, constant speed, both wheels of an axle alike. The unknowns are the two wheel
travels (heave and pitch of the body); each tyre's deflection follows from its load (Eq. 15) and
each ride height from ``RH = RH_static - (W - W_static) - (dR - dR_static)``. Per wheel the
suspension carries its static load plus half the axle's aero load, less half the plank contact
force, with ``Fd * h / L`` moved from the front axle to the rear.

Newton iterations with an analytic 2x2 Jacobian march up the speed list, each speed starting from
the previous solution (continuation); the compiled loop runs every setup of a batch. Converged
means the last Newton step and the force residual expressed as travel are both below 1e-6 mm.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ridecalc.physics.aero import eval_floor
from ridecalc.physics.car import FRONT, REAR, CarBatch
from ridecalc.physics.dynamics import (
    Q_LAG,
    Q_Z,
    Q_ZU,
    X_LAG_F,
    X_LAG_R,
    X_TH,
    X_Z,
    X_ZU_F,
    X_ZU_R,
)
from ridecalc.physics.elements import MM, G, plank_force, tyre_growth, tyre_rate
from ridecalc.physics.forces import (
    A_BAL,
    A_CDS,
    A_CZS,
    A_DDRAG_DFRH,
    A_DDRAG_DRRH,
    A_DFZF_DFRH,
    A_DFZF_DRRH,
    A_DFZR_DFRH,
    A_DFZR_DRRH,
    A_DRAG,
    A_FZF,
    A_FZR,
    NAO,
    axle_aero,
    wheel_force,
)

TOL_M = 1e-9          # 1e-6 mm
MAX_ITER = 60
MAX_STEP_M = 0.004    # Newton step limit per iteration [m]
LINE_SEARCH = 12      # halvings of a Newton step that would raise the residual
JUMP_MM = 3.0         # a jump between consecutive speeds larger than this, with a fold, is flagged

# output columns of the kernel
COLS = ("frh", "rrh", "w_f", "w_r", "dr_f", "dr_r", "tyre_f", "tyre_r", "aero_f", "aero_r", "drag",
        "czs", "cds", "ab_map", "plank_f", "plank_r", "iters", "residual", "det", "converged", "spring_f",
        "spring_r", "kw_f", "kw_r", "slope_f", "slope_r")
C = {n: i for i, n in enumerate(COLS)}
NC = len(COLS)
C_FRH, C_RRH, C_WF, C_WR, C_DRF, C_DRR = (C[k] for k in ("frh", "rrh", "w_f", "w_r", "dr_f", "dr_r"))
C_TF, C_TR, C_AF, C_AR, C_DRAG = (C[k] for k in ("tyre_f", "tyre_r", "aero_f", "aero_r", "drag"))
C_CZS, C_CDS, C_AB, C_PF, C_PR = (C[k] for k in ("czs", "cds", "ab_map", "plank_f", "plank_r"))
C_IT, C_RES, C_DET, C_CONV, C_KWF, C_KWR = (C[k] for k in ("iters", "residual", "det", "converged", "kw_f", "kw_r"))
C_SF, C_SR, C_SLF, C_SLR = C["spring_f"], C["spring_r"], C["slope_f"], C["slope_r"]
# the quarter car's kernel columns: ride height, wheel travel, tyre deflection [m], tyre and aero
# load [N], converged, d(residual)/d(travel)
QUARTER_COLS = ("rh", "w", "dr", "tyre", "aero", "converged", "slope")
QC_RH, QC_W, QC_DR, QC_TYRE, QC_AERO, QC_CONV, QC_SLOPE = range(len(QUARTER_COLS))


@njit(cache=True, error_model="numpy")
def _tyre_and_height(c, fw, w, v):
    """Tyre rate [N/m], load [N], deflection [m] and ride height [m] of corner ``c`` carrying the
    wheel force ``fw`` at wheel travel ``w`` and speed ``v`` (Eqs. 15-16; RH from the static one)."""
    t = c.tyre
    kt = tyre_rate(v, t.k0, t.t2, t.t3)
    ft = fw + c.m_unsprung * G
    dr = ft / kt + tyre_growth(v, t.t7, t.t8)
    return kt, ft, dr, c.rh_static - (w - c.w_static) - (dr - c.dr_static)


# one axle's wheel at a travel, by name (a named tuple: nothing to allocate at every evaluation)
AxleAt = namedtuple("AxleAt", ["force", "rate", "spring_defl", "tyre_load", "tyre_defl", "rh", "drh_dw", "plank",
                               "dplank_drh"])


@njit(cache=True, inline="always", error_model="numpy")
def _axle(car, b, ax, w, v):
    """One axle's wheel at travel ``w`` [m]: its force [N] and rate [N/m], the spring's deflection,
    the tyre's load [N] and deflection [m], the ride height [m] and its slope per travel, the
    plank's force [N] and slope per ride height at rest (:data:`AxleAt`)."""
    c = car.corner[b, ax]
    body = car.body[b]
    fw, kw, _, dsp = wheel_force(c, car.dtab[b, ax], w)
    kt, ft, dr, rh = _tyre_and_height(c, fw, w, v)
    pl, dpl = plank_force(rh, 0.0, body.k_plank, body.c_plank)
    return AxleAt(fw, kw, dsp, ft, dr, rh, -1.0 - kw / kt, pl, dpl)


@njit(cache=True, error_model="numpy")
def _state(car, b, w_f, w_r, v, aer, res):
    """Residuals and Jacobian at wheel travels (w_f, w_r); fills ``res`` with the intermediate values."""
    body = car.body[b]
    f = _axle(car, b, FRONT, w_f, v)
    r = _axle(car, b, REAR, w_r, v)
    axle_aero(car, b, f.rh, r.rh, v, aer)
    hl = body.h_drag / body.wheelbase
    tr = aer[A_DRAG] * hl
    g0 = f.force - car.corner[b, 0].f_static - 0.5 * (aer[A_FZF] - f.plank - tr)
    g1 = r.force - car.corner[b, 1].f_static - 0.5 * (aer[A_FZR] - r.plank + tr)
    # d(load)/d(rh_j)
    j00 = f.rate - 0.5 * (aer[A_DFZF_DFRH] - f.dplank_drh - aer[A_DDRAG_DFRH] * hl) * f.drh_dw
    j01 = -0.5 * (aer[A_DFZF_DRRH] - aer[A_DDRAG_DRRH] * hl) * r.drh_dw
    j10 = -0.5 * (aer[A_DFZR_DFRH] + aer[A_DDRAG_DFRH] * hl) * f.drh_dw
    j11 = r.rate - 0.5 * (aer[A_DFZR_DRRH] - r.dplank_drh + aer[A_DDRAG_DRRH] * hl) * r.drh_dw
    res[C_FRH] = f.rh
    res[C_RRH] = r.rh
    res[C_WF] = w_f
    res[C_WR] = w_r
    res[C_DRF] = f.tyre_defl
    res[C_DRR] = r.tyre_defl
    res[C_TF] = f.tyre_load
    res[C_TR] = r.tyre_load
    res[C_AF] = aer[A_FZF]
    res[C_AR] = aer[A_FZR]
    res[C_DRAG] = aer[A_DRAG]
    res[C_CZS] = aer[A_CZS]
    res[C_CDS] = aer[A_CDS]
    res[C_AB] = aer[A_BAL]
    res[C_PF] = f.plank
    res[C_PR] = r.plank
    res[C_KWF] = f.rate
    res[C_KWR] = r.rate
    res[C_SLF] = aer[A_DFZF_DFRH]
    res[C_SLR] = aer[A_DFZR_DRRH]
    res[C_SF] = f.spring_defl
    res[C_SR] = r.spring_defl
    return g0, g1, j00, j01, j10, j11


@njit(cache=True, error_model="numpy")
def solve_point(car, b, v, w_f, w_r, out, aer):
    """Newton on the two wheel travels from (w_f, w_r) at speed ``v``; fills ``out``; returns travels
    (``aer``: room for the aero, see axle_aero).

    Safeguarded: a step is at most MAX_STEP_M, and one that would raise the force residual is
    halved (up to LINE_SEARCH times), so kinks (a bump stop touching, the droop stop) cannot make
    the iteration cycle.
    """
    conv = 0.0
    it = 0
    at_trial = False
    g0, g1, j00, j01, j10, j11 = _state(car, b, w_f, w_r, v, aer, out)
    for it in range(1, MAX_ITER + 1):  # noqa: B007 (it is reported after the loop)
        det = j00 * j11 - j01 * j10
        if det == 0.0 or not np.isfinite(det):
            break
        d0 = -(j11 * g0 - j01 * g1) / det
        d1 = -(-j10 * g0 + j00 * g1) / det
        big = max(abs(d0), abs(d1))
        if big > MAX_STEP_M:
            d0 *= MAX_STEP_M / big
            d1 *= MAX_STEP_M / big
        res_m = max(abs(g0) / out[C_KWF], abs(g1) / out[C_KWR])
        merit = g0 * g0 + g1 * g1
        at_trial = False  # ``out`` holds the point the step goes to (not if every halving failed)
        for _ in range(LINE_SEARCH):
            n0, n1, k00, k01, k10, k11 = _state(car, b, w_f + d0, w_r + d1, v, aer, out)
            if n0 * n0 + n1 * n1 <= merit:
                at_trial = True
                break
            d0 *= 0.5
            d1 *= 0.5
        w_f += d0
        w_r += d1
        g0, g1, j00, j01, j10, j11 = n0, n1, k00, k01, k10, k11
        step = max(abs(d0), abs(d1))
        if step < TOL_M and res_m < TOL_M:
            conv = 1.0
            break
    if not (conv == 1.0 and at_trial):  # else the last trial was (w_f, w_r): ``out`` holds it
        g0, g1, j00, j01, j10, j11 = _state(car, b, w_f, w_r, v, aer, out)
    out[C_IT] = it
    out[C_RES] = max(abs(g0) / out[C_KWF], abs(g1) / out[C_KWR])
    out[C_DET] = j00 * j11 - j01 * j10
    out[C_CONV] = conv if out[C_RES] < TOL_M else 0.0
    return w_f, w_r


@njit(cache=True, error_model="numpy")
def _solve_setup(car, b, v, out):
    """Setup ``b`` at every speed, in increasing order, each from the previous solution."""
    w_f = car.corner[b, 0].w_static
    w_r = car.corner[b, 1].w_static
    aer = np.empty(NAO)
    for k in range(v.shape[0]):
        w_f, w_r = solve_point(car, b, v[k], w_f, w_r, out[b, k], aer)


@njit(cache=True, error_model="numpy")
def solve_batch(car, v, out):
    """Every setup of the batch (one thread: a command's batch is small and starts at once)."""
    for b in range(out.shape[0]):
        _solve_setup(car, b, v, out)


@njit(cache=True, parallel=True, error_model="numpy")
def solve_batch_parallel(car, v, out):
    """The same on every core, for big batches (compiled the first time one comes)."""
    for b in prange(out.shape[0]):
        _solve_setup(car, b, v, out)


PARALLEL_POINTS = 20_000  # setups x speeds from which solve() uses every core


@dataclass
class QSResult:
    """Quasi-static solution of a batch: arrays of shape (setups, speeds), SI unless named."""

    speed_kph: np.ndarray
    raw: np.ndarray          # (B, K, NC)
    wheelbase_m: np.ndarray  # (B,)
    bump_engage_m: np.ndarray  # (B, 2) spring deflection where each bump stop touches
    domain: tuple

    def __getitem__(self, name: str) -> np.ndarray:
        return self.raw[..., C[name]]

    @property
    def converged(self) -> np.ndarray:
        return self["converged"] > 0

    def states(self, batch: CarBatch) -> np.ndarray:
        """The model's state vectors (B, K, 10) at these equilibria (see :func:`equilibrium_states`)."""
        return equilibrium_states(batch, self)

    def trend(self) -> list[np.ndarray]:
        """FRH, RRH [mm], pitch as rake [deg] and downforce [N] (B, K): what a time-domain run
        oscillates about."""
        return [self["frh"] / MM, self["rrh"] / MM, self.rake_deg, self["aero_f"] + self["aero_r"]]

    @property
    def balance_front(self) -> np.ndarray:
        tot = self["aero_f"] + self["aero_r"]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(tot > 0, self["aero_f"] / np.where(tot > 0, tot, 1.0), self["ab_map"])

    @property
    def rake_deg(self) -> np.ndarray:
        return np.degrees(np.arctan((self["rrh"] - self["frh"]) / self.wheelbase_m[:, None]))

    @property
    def bump_engaged(self) -> np.ndarray:
        return self.raw[..., [C_SF, C_SR]] > self.bump_engage_m[:, None, :]

    def first_bump_contact(self, b: int = 0) -> dict[str, int]:
        """Per axle whose bump stop setup ``b`` touches: the index of the first speed it does."""
        eng = self.bump_engaged[b]
        return {axle: int(np.argmax(eng[:, j])) for j, axle in enumerate(("front", "rear")) if eng[:, j].any()}

    @property
    def outside_map(self) -> np.ndarray:
        x0, x1, y0, y1 = self.domain
        f, r = self["frh"] / MM, self["rrh"] / MM
        return (f < x0 - 1e-9) | (f > x1 + 1e-9) | (r < y0 - 1e-9) | (r > y1 + 1e-9)

    @property
    def implausible(self) -> np.ndarray:
        """Converged rows whose aero no car has: front balance outside 0-100 % or negative drag (the
        map's fit extrapolated far outside its domain)."""
        bal = self.balance_front
        return self.converged & ((bal < 0) | (bal > 1) | (self["drag"] < 0))

    def outside_by_mm(self) -> np.ndarray:
        """How far outside the map's domain the ride heights are [mm], 0 inside (B, K)."""
        x0, x1, y0, y1 = self.domain
        f, r = self["frh"] / MM, self["rrh"] / MM
        return np.maximum.reduce([x0 - f, f - x1, y0 - r, r - y1, np.zeros_like(f)])

    @property
    def plank_contact(self) -> np.ndarray:
        return (self["frh"] <= 0) | (self["rrh"] <= 0)

    @property
    def fold(self) -> np.ndarray:
        """Speeds where the branch ends: the Jacobian's determinant changes sign, the solution
        jumps to another branch (snap-down), or there is none."""
        det = self["det"]
        flip = np.zeros_like(det, dtype=bool)
        flip[:, 1:] = np.sign(det[:, 1:]) != np.sign(det[:, :-1])
        return flip | ~self.converged | jumps(self["frh"]) | jumps(self["rrh"])


def jumps(rh_m: np.ndarray) -> np.ndarray:
    """Steps between consecutive speeds that are a jump between branches, not a slope: more than
    JUMP_MM and more than four times the steps on either side (B, K boolean, True at the speed
    after the jump)."""
    d = np.abs(np.diff(rh_m, axis=-1)) / MM
    out = np.zeros(rh_m.shape, dtype=bool)
    if d.shape[-1] == 0:
        return out
    prev = np.concatenate([np.full(d.shape[:-1] + (1,), np.inf), d[..., :-1]], axis=-1)
    nxt = np.concatenate([d[..., 1:], np.full(d.shape[:-1] + (1,), np.inf)], axis=-1)
    near = np.minimum(np.where(np.isinf(prev), nxt, prev), np.where(np.isinf(nxt), prev, nxt))
    out[..., 1:] = (d > JUMP_MM) & (d > 4 * near)
    return out


def solve(batch: CarBatch, speed_kph) -> QSResult:
    """Quasi-static solution of every setup of ``batch`` at every speed (sorted ascending)."""
    v_kph = np.asarray(speed_kph, dtype=float)
    order = np.argsort(v_kph, kind="stable")
    v = v_kph[order] / 3.6
    out = np.zeros((batch.size, v.size, NC))
    kernel = solve_batch_parallel if batch.size * v.size >= PARALLEL_POINTS and batch.size > 1 else solve_batch
    kernel(batch.arrays, v, out)
    if np.array_equal(order, np.arange(order.size)):  # given in order (a trend's grid: no copy)
        raw = out
    else:
        raw = np.empty_like(out)
        raw[:, order] = out
    m = batch.maps.czs
    return QSResult(v_kph, raw, batch.col("wheelbase"),
                    np.stack([batch.col("spring.d_bump", 0), batch.col("spring.d_bump", 1)], 1), m.domain)


def equilibrium_states(batch: CarBatch, res: QSResult) -> np.ndarray:
    """Half-car state vectors (B, K, 10) at the quasi-static equilibria, on a flat road."""
    a, bb, L = batch.col("a"), batch.col("b"), batch.col("wheelbase")
    x = np.zeros(res.raw.shape[:2] + (batch.model.n_states,))
    zbf = res["frh"] - batch.col("rh_static", 0)[:, None]
    zbr = res["rrh"] - batch.col("rh_static", 1)[:, None]
    x[..., X_Z] = (bb[:, None] * zbf + a[:, None] * zbr) / L[:, None]
    x[..., X_TH] = (zbf - zbr) / L[:, None]
    x[..., X_ZU_F] = zbf + res["w_f"] - batch.col("w_static", 0)[:, None]
    x[..., X_ZU_R] = zbr + res["w_r"] - batch.col("w_static", 1)[:, None]
    x[..., X_LAG_F] = res["aero_f"]
    x[..., X_LAG_R] = res["aero_r"]
    return x


@njit(cache=True, error_model="numpy")
def _quarter_residual(car, b, w, v):
    c = car.corner[b, 0]
    body = car.body[b]
    fw, kw, _, _ = wheel_force(c, car.dtab[b, FRONT], w)
    kt, ft, dr, rh = _tyre_and_height(c, fw, w, v)
    drdw = -1.0 - kw / kt
    q = 0.5 * body.rho * v * v
    cz, dcz = eval_floor(car.floor_rh, car.floor_c, rh / MM)
    cz, dcz = cz * body.czs_scale, dcz * body.czs_scale
    load = q * (cz + body.upper_czs)
    dload = q * dcz / MM
    pl, dpl = plank_force(rh, 0.0, body.k_plank, body.c_plank)  # at rest
    g = fw - c.f_static - load + pl
    dg = kw - (dload - dpl) * drdw
    return g, dg, rh, dr, ft, load, kw


@njit(cache=True, error_model="numpy")
def solve_quarter_batch(car, v, out):
    """Quarter car: Newton on the wheel travel, marching up the speeds; ``out[b, k]`` holds the
    ``QUARTER_COLS``."""
    for b in range(out.shape[0]):
        w = car.corner[b, 0].w_static
        for k in range(v.shape[0]):
            conv = 0.0
            g, dg, rh, dr, ft, load, kw = _quarter_residual(car, b, w, v[k])
            for _ in range(MAX_ITER):
                step = -g / dg
                if abs(step) > MAX_STEP_M:
                    step = MAX_STEP_M * np.sign(step)
                res_m = abs(g) / kw
                for _ in range(LINE_SEARCH):  # halve a step that would raise the residual
                    g1, dg1, rh, dr, ft, load, kw1 = _quarter_residual(car, b, w + step, v[k])
                    if abs(g1) <= abs(g):
                        break
                    step *= 0.5
                w += step
                g, dg, kw = g1, dg1, kw1
                if abs(step) < TOL_M and res_m < TOL_M:
                    conv = 1.0
                    break
            g, dg, rh, dr, ft, load, kw = _quarter_residual(car, b, w, v[k])
            out[b, k, QC_RH] = rh
            out[b, k, QC_W] = w
            out[b, k, QC_DR] = dr
            out[b, k, QC_TYRE] = ft
            out[b, k, QC_AERO] = load
            out[b, k, QC_CONV] = conv if abs(g) / kw < TOL_M else 0.0
            out[b, k, QC_SLOPE] = dg


@dataclass
class QuarterQS:
    """Quasi-static solution of a batch of quarter cars: ``raw`` (B, K, QUARTER_COLS) as
    :func:`solve_quarter_batch` writes it; ``res["rh"]`` is one column by name."""

    speed_kph: np.ndarray
    raw: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.raw[..., QUARTER_COLS.index(name)]

    @property
    def converged(self) -> np.ndarray:
        return self.raw[..., QC_CONV] > 0

    @property
    def fold(self) -> np.ndarray:
        return ~self.converged | jumps(self["rh"])

    @property
    def implausible(self) -> np.ndarray:
        """A floor curve's aero is a downforce only: nothing a quarter-car row can get wrong."""
        return np.zeros(self.raw.shape[:2], dtype=bool)

    @property
    def plank_contact(self) -> np.ndarray:
        return self["rh"] <= 0

    def states(self, batch: CarBatch) -> np.ndarray:
        return quarter_states(batch, self.raw, self.speed_kph)

    def trend(self) -> list[np.ndarray]:
        """The same four channels as the half car's: its one ride height twice, no pitch."""
        rh = self["rh"] / MM
        return [rh, rh, np.zeros_like(rh), self["aero"]]


def solve_model(batch: CarBatch, speed_kph):
    """The quasi-static solution of a batch of either model (a :class:`QSResult` or a :class:`QuarterQS`)."""
    if batch.model.half:
        return solve(batch, speed_kph)
    return QuarterQS(np.asarray(speed_kph, float), solve_quarter(batch, speed_kph))


def solve_quarter(batch: CarBatch, speed_kph) -> np.ndarray:
    v = np.asarray(speed_kph, dtype=float) / 3.6
    out = np.zeros((batch.size, v.size, len(QUARTER_COLS)))
    solve_quarter_batch(batch.arrays, v, out)
    return out


def quarter_states(batch: CarBatch, out: np.ndarray, speed_kph) -> np.ndarray:
    """Quarter-car state vectors (B, K, 5) at the quasi-static equilibria."""
    x = np.zeros(out.shape[:2] + (batch.model.n_states,))
    x[..., Q_Z] = out[..., QC_RH] - batch.col("rh_static", 0)[:, None]
    x[..., Q_ZU] = x[..., Q_Z] + out[..., QC_W] - batch.col("w_static", 0)[:, None]
    # the lag state holds the floor share only; the upper-body load is not lagged
    q = 0.5 * batch.col("rho")[:, None] * (np.asarray(speed_kph, float)[None, :] / 3.6) ** 2
    x[..., Q_LAG] = out[..., QC_AERO] - q * batch.col("upper_czs")[:, None]
    return x
