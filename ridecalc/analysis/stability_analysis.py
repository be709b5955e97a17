"""Linear stability of the dynamic models about the quasi-static equilibrium.

At each speed the right-hand side of the time-domain model (aero lag states included) is
linearised by central differences about the equilibrium at constant speed on a flat road. A
central difference across a damper's kink gives the mean of its bump and rebound slopes, which is
the linearisation the spec asks for. Each complex pair of eigenvalues is an oscillatory mode with
frequency |Im|/2pi and damping ratio -Re/|lambda| (pairs with a ratio of 0.99 or more count as
real roots); the onset is the lowest speed where the least
damped oscillatory mode's ratio crosses zero (linear interpolation); a real eigenvalue crossing
zero is a static divergence (snap-down).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ridecalc.physics.car import CarBatch
from ridecalc.physics.dynamics import NO, rhs
from ridecalc.physics.models import HALF, QUARTER

# A complex pair this close to critical damping is two nearly equal real roots split by
# round-off (the two aero lags share one time constant): not an oscillation.
OVERDAMPED = 0.99
# Where two modes have their kinetic energy mostly in one coordinate, the second goes to another
# coordinate only if at least this share of its energy is there (else it is not shown: an aero-lag
# mode riding on the body, say).
MIN_SHARE = 0.2
_N_MECH_HALF, _N_MECH_QUARTER, _HALF_CODE = HALF.n_mechanical, QUARTER.n_mechanical, HALF.code
_N_LAG_HALF, _N_LAG_QUARTER = len(HALF.lags), len(QUARTER.lags)


@dataclass
class StabilityResult:
    """Modes per setup and speed: arrays (B, K, M), column m the mode named ``names[m]`` (by where
    its kinetic energy is); nan where that mode is not oscillatory."""

    speed_kph: np.ndarray
    freq_hz: np.ndarray
    zeta: np.ndarray
    mode: np.ndarray            # (B, K, M) index into names
    names: tuple
    max_real_eig: np.ndarray    # (B, K) largest real eigenvalue among the non-oscillatory ones
    onset_kph: np.ndarray       # (B,) nan if none
    onset_hz: np.ndarray        # (B,)
    onset_mode: list
    divergence_kph: np.ndarray  # (B,)

    @property
    def min_zeta(self) -> np.ndarray:
        """(B, K) the least damping ratio among the oscillatory modes shown, NaN where none is."""
        z = np.where(np.isnan(self.zeta), np.inf, self.zeta).min(axis=2)
        return np.where(np.isfinite(z), z, np.nan)

    @property
    def stable(self) -> np.ndarray:
        """(B, K) every mode damped and no real root above zero."""
        return (np.nan_to_num(self.min_zeta, nan=-1.0) > 0) & (self.max_real_eig <= 0)


@njit(cache=True, parallel=True, error_model="numpy")
def jacobians(car, x_eq, v, out):
    """Central-difference Jacobians of the right-hand side at every equilibrium x_eq[b, k] and
    speed v[k] (constant speed, flat road): out[b, k] is n x n."""
    nb, nk, n = x_eq.shape
    n_mech = _N_MECH_HALF if car.model == _HALF_CODE else _N_MECH_QUARTER
    n_lag = _N_LAG_HALF if car.model == _HALF_CODE else _N_LAG_QUARTER
    for job in prange(nb * nk):
        b = job // nk
        k = job % nk
        f = np.empty((2, n))  # the right-hand side a step up and a step down
        rec = np.empty(NO)
        u = (v[k], 0.0, 0.0, 0.0, 0.0, 0.0)  # the inputs (INPUTS): constant speed, flat road
        x = x_eq[b, k].copy()
        for i in range(n):
            # positions and rates (a mass damper's too) by 1e-7; aero lags [N] relative to their size
            h = 1e-4 * max(10.0, abs(x[i])) if n_mech <= i < n_mech + n_lag else 1e-7
            xi = x[i]
            for side in range(2):  # one call site of the (inlined) right-hand side
                x[i] = xi + h if side == 0 else xi - h
                rhs(car, b, x, u, f[side], rec)
            x[i] = xi
            for r in range(n):
                out[b, k, r, i] = (f[0, r] - f[1, r]) / (2.0 * h)


def _masses(batch: CarBatch) -> np.ndarray:
    """(B, M) masses and inertia of the coordinates modes are named after (``Layout.coordinates``),
    for naming modes by kinetic energy; an inerter's inertance counts with its axle, a mass
    damper's mass with its own travel (``inerter_wheel``: the axle's inertance at the wheel, both
    wheels)."""
    if batch.model.half:
        cols = [batch.col("m_sprung"), batch.col("i_pitch")] + [2 * batch.col("m_unsprung", i)
                                                                 + batch.col("inerter_wheel", i) for i in (0, 1)]
    else:
        cols = [batch.col("m_sprung"), batch.col("m_unsprung", 0) + 0.5 * batch.col("inerter_wheel", 0)]
    if batch.model.extras:
        cols.append(batch.col("md_mass"))
    return np.stack(cols, axis=1)


INERT_ROOT = 1e9  # 1/s: where a setup's unused mass-damper states are put in its eigenvalues
EIG_THREADS_FROM = 2000  # matrices from which the eigenvalues are split over two threads


def _eig(jac: np.ndarray):
    """np.linalg.eig of every matrix of ``jac`` (B, K, n, n); big batches in two halves on two
    threads (numpy's LAPACK loop releases the GIL, and each matrix's result is the same alone)."""
    nb = jac.shape[0]
    if nb < 2 or nb * jac.shape[1] < EIG_THREADS_FROM:
        return np.linalg.eig(jac)
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        (la, va), (lb, vb) = pool.map(np.linalg.eig, (jac[: nb // 2], jac[nb // 2:]))
    return np.concatenate([la, lb]), np.concatenate([va, vb])


def analyse(batch: CarBatch, x_eq: np.ndarray, speed_kph: np.ndarray) -> StabilityResult:
    """Modes of every setup (axis 0 of ``x_eq``) at every speed (axis 1), all at once."""
    nb, nk, nx = x_eq.shape
    lay = batch.model
    names = lay.modes
    nm = len(names)
    vel = np.array([v for _, v in lay.coordinates])
    jac = np.zeros((nb, nk, nx, nx))
    jacobians(batch.arrays, np.ascontiguousarray(x_eq), np.asarray(speed_kph, float) / 3.6, jac)
    ok = np.isfinite(jac).all(axis=(2, 3))
    jac[~ok] = 0.0
    if lay.extras:
        # a setup without a mass damper in a batch with them: its damper states rest, decoupled;
        # their roots go far left, so that they are never that setup's largest real root
        none = np.flatnonzero(batch.col("md_mass") == 0)
        for i, _ in lay.coordinates[lay.n_positions:]:
            jac[none[:, None], :, [i, i + 1], [i, i + 1]] = -INERT_ROOT
    lam, vec = _eig(jac)                                             # (B, K, n), (B, K, n, n)
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 1.0)
    osc = (lam.imag > 0) & (zeta < OVERDAMPED) & ok[..., None]
    real = ((lam.imag == 0) | (zeta >= OVERDAMPED)) & ok[..., None]
    maxreal = np.where(real, lam.real, -np.inf).max(axis=2)
    maxreal[~ok] = -np.inf
    # name each mode by where its kinetic energy is (velocity part of the eigenvector), one mode
    # per coordinate, so that a column is one mode across speeds even where two cross in frequency
    m = _masses(batch)[:, None, :, None]                          # (B, 1, M, 1)
    energy = m * np.abs(vec[:, :, vel, :]) ** 2                      # (B, K, M, n)
    share = energy / np.maximum(energy.sum(axis=2, keepdims=True), 1e-300)
    col = _assign(share, osc, lam.imag)                              # (B, K, n): coordinate or -1
    freq = np.full((nb, nk, nm), np.nan)
    zeta_m = np.full((nb, nk, nm), np.nan)
    bi, ki, ei = np.nonzero(col >= 0)
    ci = col[bi, ki, ei]
    freq[bi, ki, ci] = lam.imag[bi, ki, ei] / (2 * np.pi)
    zeta_m[bi, ki, ci] = zeta[bi, ki, ei]
    kind = np.where(np.isfinite(freq), np.arange(nm)[None, None, :], -1)
    # the onset looks at every oscillatory eigenvalue, shown in a column or not
    onset, onset_hz, onset_mode, diverge = _onsets(np.asarray(speed_kph, float),
                                                   np.where(osc, lam.imag / (2 * np.pi), np.nan),
                                                   np.where(osc, zeta, np.nan), col, maxreal, names)
    return StabilityResult(np.asarray(speed_kph, float), freq, zeta_m, kind, names, maxreal, onset, onset_hz,
                           onset_mode, diverge)


def _assign(share, osc, imag):
    """The coordinate each oscillatory eigenvalue belongs to: where its kinetic energy mostly is,
    and where two claim one coordinate, the assignment with the most energy in place (scipy's
    linear_sum_assignment) as long as a mode has MIN_SHARE of its energy where it is put; -1 for
    the others (real roots, the conjugates)."""
    nm = share.shape[2]
    col = np.where(osc, np.argmax(share, axis=2), -1)               # (B, K, n)
    # clashes: more oscillatory eigenvalues on one coordinate than one
    counts = np.stack([(col == c).sum(axis=2) for c in range(nm)], axis=2)
    for b, k in zip(*np.nonzero((counts > 1).any(axis=2))):
        from scipy.optimize import linear_sum_assignment  # only where modes clash (0.2 s to import)

        ev = np.flatnonzero(osc[b, k])
        ev = ev[np.argsort(imag[b, k, ev])][:nm]                     # at most one per coordinate
        rows, cols = linear_sum_assignment(-share[b, k][:, ev])
        keep = share[b, k][rows, ev[cols]] >= MIN_SHARE  # a mode with little energy there is not that mode
        col[b, k] = -1
        col[b, k, ev[cols[keep]]] = rows[keep]
    return col


def _onsets(speed, freq, zeta, kind, maxreal, names):
    """First zero crossing of the least damped mode's ratio (interpolated), and of a real root."""
    nb = freq.shape[0]
    onset = np.full(nb, np.nan)
    onset_hz = np.full(nb, np.nan)
    onset_mode = [""] * nb
    diverge = np.full(nb, np.nan)
    zmin = np.nanmin(np.where(np.isnan(zeta), np.inf, zeta), axis=2)   # (B, K)
    for b in range(nb):  # one pass per setup over its speeds, after the batched eigen-analysis
        bad = np.flatnonzero(zmin[b] < 0)
        if bad.size:
            k = int(bad[0])
            if k == 0 or not np.isfinite(zmin[b, k - 1]):
                onset[b] = speed[k]
            else:
                z0, z1 = zmin[b, k - 1], zmin[b, k]
                onset[b] = speed[k - 1] + z0 / (z0 - z1) * (speed[k] - speed[k - 1])
            mm = int(np.nanargmin(zeta[b, k]))
            onset_hz[b] = freq[b, k, mm]
            onset_mode[b] = names[kind[b, k, mm]] if kind[b, k, mm] >= 0 else "coupled (aero lag)"
        up = np.flatnonzero(maxreal[b] > 0)
        if up.size:
            diverge[b] = speed[up[0]]
    return onset, onset_hz, onset_mode, diverge
