"""Linear stability of the dynamic models about the quasi-static equilibrium (SPEC section 5).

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

from ridecalc.dynamics import rhs_one

# A complex pair this close to critical damping is two nearly equal real roots split by
# round-off (the two aero lags share one time constant): not an oscillation.
OVERDAMPED = 0.99
MODE_NAMES_HALF = ("heave", "pitch", "front hop", "rear hop")
MODE_NAMES_QUARTER = ("body", "wheel hop")


@dataclass
class StabilityResult:
    """Modes per setup and speed: arrays (B, K, M), sorted by frequency; nan where absent."""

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

    def min_zeta(self) -> np.ndarray:
        return np.nanmin(self.zeta, axis=2)


def jacobian(model, p, b, dtab, surf, floor, x, v):
    """Central-difference Jacobian of the right-hand side at state ``x`` and speed ``v``."""
    n = x.size
    jac = np.empty((n, n))
    s0, s1, s2 = surf
    fx, fc = floor
    n_mech = 8 if model == 0 else 4
    for i in range(n):
        h = 1e-7 if i < n_mech else 1e-4 * max(10.0, abs(x[i]))
        xp = x.copy()
        xm = x.copy()
        xp[i] += h
        xm[i] -= h
        fp, _ = rhs_one(model, p, b, dtab, s0, s1, s2, fx, fc, xp, v, 0.0, 0.0, 0.0, 0.0, 0.0)
        fm, _ = rhs_one(model, p, b, dtab, s0, s1, s2, fx, fc, xm, v, 0.0, 0.0, 0.0, 0.0, 0.0)
        jac[:, i] = (fp - fm) / (2 * h)
    return jac


def _classify(vec: np.ndarray, model: int, masses: np.ndarray) -> int:
    """Which body a mode moves most, by the kinetic energy in its eigenvector's velocities.

    Half car: 0 heave, 1 pitch (body), 2 front hop, 3 rear hop (axles); quarter car: 0 body,
    1 wheel hop.
    """
    n = masses.size
    energy = masses * np.abs(vec[n:2 * n]) ** 2
    return int(np.argmax(energy))


def modes(model: int, jac: np.ndarray, masses: np.ndarray):
    vals, vecs = np.linalg.eig(jac)
    out = []
    real = []
    for k, lam in enumerate(vals):
        zeta = -lam.real / abs(lam) if lam != 0 else 1.0
        if lam.imag > 0 and zeta < OVERDAMPED:
            out.append((abs(lam.imag) / (2 * np.pi), zeta, _classify(vecs[:, k], model, masses)))
        elif lam.imag >= 0 and zeta >= OVERDAMPED or lam.imag == 0:
            real.append(lam.real)
    out.sort()
    return out, (max(real) if real else -np.inf)


def _masses(model: int, p, b: int) -> np.ndarray:
    from ridecalc.car import AX, GL, NA

    if model == 0:
        return np.array([p[b, GL["MS"]], p[b, GL["IYY"]], 2 * p[b, AX["MU"]], 2 * p[b, NA + AX["MU"]]])
    return np.array([p[b, GL["MS"]], p[b, AX["MU"]]])


def analyse(model: int, p, dtab, surf, floor, x_eq: np.ndarray, speed_kph: np.ndarray) -> StabilityResult:
    """Modes of every setup (axis 0 of ``x_eq``) at every speed (axis 1)."""
    nb, nk, nx = x_eq.shape
    nm = 4 if model == 0 else 2
    names = MODE_NAMES_HALF if model == 0 else MODE_NAMES_QUARTER
    freq = np.full((nb, nk, nm), np.nan)
    zeta = np.full((nb, nk, nm), np.nan)
    kind = np.full((nb, nk, nm), -1)
    maxreal = np.full((nb, nk), -np.inf)
    for b in range(nb):
        for k in range(nk):
            v = speed_kph[k] / 3.6
            jac = jacobian(model, p, b, dtab, surf, floor, x_eq[b, k], v)
            if not np.all(np.isfinite(jac)):
                continue
            mm, mr = modes(model, jac, _masses(model, p, b))
            for m, (f, z, c) in enumerate(mm[:nm]):
                freq[b, k, m], zeta[b, k, m], kind[b, k, m] = f, z, c
            maxreal[b, k] = mr
    onset = np.full(nb, np.nan)
    onset_hz = np.full(nb, np.nan)
    onset_mode = [""] * nb
    diverge = np.full(nb, np.nan)
    for b in range(nb):
        zmin = np.nanmin(np.where(np.isnan(zeta[b]), np.inf, zeta[b]), axis=1)
        for k in range(nk):
            if zmin[k] < 0:
                if k == 0:
                    onset[b] = speed_kph[0]
                    kk, frac = 0, 0.0
                else:
                    z0, z1 = zmin[k - 1], zmin[k]
                    frac = z0 / (z0 - z1) if np.isfinite(z0) else 1.0
                    onset[b] = speed_kph[k - 1] + frac * (speed_kph[k] - speed_kph[k - 1])
                    kk = k
                m = int(np.nanargmin(zeta[b, kk]))
                onset_hz[b] = freq[b, kk, m]
                onset_mode[b] = names[kind[b, kk, m]] if kind[b, kk, m] >= 0 else "?"
                break
        for k in range(nk):
            if maxreal[b, k] > 0:
                diverge[b] = speed_kph[k]
                break
    return StabilityResult(np.asarray(speed_kph, float), freq, zeta, kind, names, maxreal, onset, onset_hz,
                           onset_mode, diverge)
