"""Aero maps, their fits, the decay functions and the unsteady lag.

Every fitted map, whatever the method, becomes a grid of bicubic patches: cell (i, j) holds 16
coefficients ``a[p, q]`` of ``sum a_pq u^p v^q`` with ``u = (FRH - x_i) / hx`` and
``v = (RRH - y_j) / hy`` (FRH, RRH in mm). The Eq. 2 polynomial is one patch over the whole
domain (extrapolated outside it), linear interpolation is bilinear patches, cubic interpolation is
scipy's bicubic interpolating spline written patch by patch. One compiled evaluator serves the
quasi-static solver and the time-domain kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ridecalc.errors import InputError
from ridecalc.mapfile import MapData

# Eq. 2 monomials (powers of FRH, RRH): a1 F^3, a2 R^3, a3 F^2 R, a4 F R^2, a5 F^2, a6 R^2,
# a7 F R, a8 F, a9 R, a10.
EQ2_POWERS = ((3, 0), (0, 3), (2, 1), (1, 2), (2, 0), (0, 2), (1, 1), (1, 0), (0, 1), (0, 0))


@dataclass(frozen=True)
class Surface:
    """A fitted map quantity as bicubic patches; values in absolute units (m^2, or fraction)."""

    x_edges: np.ndarray        # FRH cell edges [mm]
    y_edges: np.ndarray        # RRH cell edges [mm]
    coeffs: np.ndarray         # (ncx, ncy, 4, 4)
    method: str
    domain: tuple[float, float, float, float]  # frh min, max, rrh min, max [mm]
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    eq2: np.ndarray | None = None  # a1..a10 in mm units, polynomial fit only

    def __call__(self, frh_mm, rrh_mm, derivatives: bool = False):
        f = np.asarray(frh_mm, dtype=float)
        r = np.asarray(rrh_mm, dtype=float)
        f, r = np.broadcast_arrays(f, r)
        out = np.empty((3,) + f.shape)
        _eval_many(self.x_edges, self.y_edges, self.coeffs, f.ravel(), r.ravel(), out.reshape(3, -1))
        return (out[0], out[1], out[2]) if derivatives else out[0]

    def inside(self, frh_mm, rrh_mm):
        x0, x1, y0, y1 = self.domain
        return (frh_mm >= x0) & (frh_mm <= x1) & (rrh_mm >= y0) & (rrh_mm <= y1)


@njit(cache=True)
def eval_surface(xe, ye, c, x, y):
    """Value and partial derivatives (per mm) of a patch surface at (x, y) [mm]."""
    nx = xe.shape[0] - 1
    ny = ye.shape[0] - 1
    i = np.searchsorted(xe, x) - 1
    j = np.searchsorted(ye, y) - 1
    i = min(max(i, 0), nx - 1)
    j = min(max(j, 0), ny - 1)
    hx = xe[i + 1] - xe[i]
    hy = ye[j + 1] - ye[j]
    u = (x - xe[i]) / hx
    v = (y - ye[j]) / hy
    pu = (1.0, u, u * u, u * u * u)
    dpu = (0.0, 1.0, 2.0 * u, 3.0 * u * u)
    pv = (1.0, v, v * v, v * v * v)
    dpv = (0.0, 1.0, 2.0 * v, 3.0 * v * v)
    val = 0.0
    du = 0.0
    dv = 0.0
    for p in range(4):
        for q in range(4):
            a = c[i, j, p, q]
            val += a * pu[p] * pv[q]
            du += a * dpu[p] * pv[q]
            dv += a * pu[p] * dpv[q]
    return val, du / hx, dv / hy


@njit(cache=True)
def eval_surface_value(xe, ye, c, x, y):
    """Value only of a patch surface at (x, y) [mm] (the time domain needs no slopes), by Horner."""
    nx = xe.shape[0] - 1
    ny = ye.shape[0] - 1
    i = 0
    j = 0
    if nx > 1:  # one patch (the Eq. 2 polynomial) needs no search
        i = min(max(np.searchsorted(xe, x) - 1, 0), nx - 1)
    if ny > 1:
        j = min(max(np.searchsorted(ye, y) - 1, 0), ny - 1)
    u = (x - xe[i]) / (xe[i + 1] - xe[i])
    v = (y - ye[j]) / (ye[j + 1] - ye[j])
    val = 0.0
    for pp in range(3, -1, -1):
        row = ((c[i, j, pp, 3] * v + c[i, j, pp, 2]) * v + c[i, j, pp, 1]) * v + c[i, j, pp, 0]
        val = val * u + row
    return val


@njit(cache=True)
def _eval_many(xe, ye, c, x, y, out):
    for k in range(x.shape[0]):
        out[0, k], out[1, k], out[2, k] = eval_surface(xe, ye, c, x[k], y[k])


def _domain(data: MapData) -> tuple[float, float, float, float]:
    return (float(data.frh_mm.min()), float(data.frh_mm.max()),
            float(data.rrh_mm.min()), float(data.rrh_mm.max()))


def fit_polynomial(data: MapData) -> Surface:
    """Eq. 2 by least squares on every given point (grid or scattered); missing cells skipped."""
    if data.values.size < len(EQ2_POWERS):
        raise InputError(f"{data.file}: the Eq. 2 fit needs at least {len(EQ2_POWERS)} points "
                         f"(found {data.values.size})")
    x0, x1, y0, y1 = _domain(data)
    hx, hy = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
    u, v = (data.frh_mm - x0) / hx, (data.rrh_mm - y0) / hy
    a = np.column_stack([u ** p * v ** q for p, q in EQ2_POWERS])
    sol, *_ = np.linalg.lstsq(a, data.values, rcond=None)
    if np.linalg.matrix_rank(a) < len(EQ2_POWERS):
        raise InputError(f"{data.file}: the points do not determine the Eq. 2 polynomial "
                         "(they lie on too few distinct FRH or RRH values)")
    coeffs = np.zeros((1, 1, 4, 4))
    for (p, q), s in zip(EQ2_POWERS, sol):
        coeffs[0, 0, p, q] = s
    surf = Surface(np.array([x0, x0 + hx]), np.array([y0, y0 + hy]), coeffs, "polynomial", (x0, x1, y0, y1))
    res = data.values - surf(data.frh_mm, data.rrh_mm)
    return Surface(surf.x_edges, surf.y_edges, coeffs, "polynomial", surf.domain, res, _eq2_mm(sol, x0, y0, hx, hy))


def _eq2_mm(sol, x0, y0, hx, hy) -> np.ndarray:
    """Re-express the scaled fit as a1..a10 of Eq. 2 in FRH, RRH [mm]."""
    pts = np.array([[x, y] for x in np.linspace(x0, x0 + hx, 5) for y in np.linspace(y0, y0 + hy, 5)])
    uu, vv = (pts[:, 0] - x0) / hx, (pts[:, 1] - y0) / hy
    val = sum(s * uu ** p * vv ** q for (p, q), s in zip(EQ2_POWERS, sol))
    a = np.column_stack([pts[:, 0] ** p * pts[:, 1] ** q for p, q in EQ2_POWERS])
    return np.linalg.solve(a.T @ a, a.T @ val)


def _full_grid(data: MapData, poly: Surface):
    if data.grid is None:
        raise InputError(f"{data.file}: cubic and linear interpolation need a grid map; "
                         "scattered points take fit: polynomial")
    fa, ra, v = data.grid
    v = v.copy()
    hole = ~np.isfinite(v)
    if hole.any():  # filled from the Eq. 2 fit of the same map, and reported as missing
        ff, rr = np.meshgrid(fa, ra, indexing="ij")
        v[hole] = poly(ff[hole], rr[hole])
    return fa, ra, v


def fit_linear(data: MapData) -> Surface:
    fa, ra, v = _full_grid(data, fit_polynomial(data))
    c = np.zeros((len(fa) - 1, len(ra) - 1, 4, 4))
    c[:, :, 0, 0] = v[:-1, :-1]
    c[:, :, 1, 0] = v[1:, :-1] - v[:-1, :-1]
    c[:, :, 0, 1] = v[:-1, 1:] - v[:-1, :-1]
    c[:, :, 1, 1] = v[1:, 1:] - v[1:, :-1] - v[:-1, 1:] + v[:-1, :-1]
    return Surface(fa, ra, c, "linear", _domain(data), np.zeros(data.values.size))


_HERMITE = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [-3, 3, -2, -1], [2, -2, 1, 1]])


def fit_cubic(data: MapData) -> Surface:
    """scipy's bicubic interpolating spline, rewritten exactly as Hermite patches per cell."""
    from scipy.interpolate import RectBivariateSpline  # lazy: only this fit needs it

    fa, ra, v = _full_grid(data, fit_polynomial(data))
    if len(fa) < 4 or len(ra) < 4:
        raise InputError(f"{data.file}: cubic interpolation needs at least 4 FRH and 4 RRH values")
    spl = RectBivariateSpline(fa, ra, v, kx=3, ky=3, s=0)
    f = spl(fa, ra)
    fx = spl(fa, ra, dx=1)
    fy = spl(fa, ra, dy=1)
    fxy = spl(fa, ra, dx=1, dy=1)
    nx, ny = len(fa) - 1, len(ra) - 1
    c = np.zeros((nx, ny, 4, 4))
    for i in range(nx):
        hx = fa[i + 1] - fa[i]
        for j in range(ny):
            hy = ra[j + 1] - ra[j]
            s = np.s_[i:i + 2, j:j + 2]
            m = np.block([[f[s], fy[s] * hy], [fx[s] * hx, fxy[s] * hx * hy]])
            c[i, j] = _HERMITE @ m @ _HERMITE.T
    return Surface(fa, ra, c, "cubic", _domain(data), np.zeros(data.values.size))


FITS = {"polynomial": fit_polynomial, "cubic": fit_cubic, "linear": fit_linear}


def fit(data: MapData, method: str) -> Surface:
    return FITS[method](data)


def scaled(surface: Surface, factor: float, offset: float = 0.0) -> Surface:
    """The same surface times ``factor`` plus ``offset`` (relative values made absolute, Eq. 3 deltas)."""
    c = surface.coeffs * factor
    c[:, :, 0, 0] += offset
    eq2 = None if surface.eq2 is None else surface.eq2 * factor + np.r_[np.zeros(9), offset]
    return Surface(surface.x_edges, surface.y_edges, c, surface.method, surface.domain,
                   surface.residuals * factor, eq2)


def wing_delta(b: list[float], c: float, angle_deg: float) -> float:
    """Eq. 3: b1 alpha^2 + b2 alpha + b3 + c."""
    return b[0] * angle_deg ** 2 + b[1] * angle_deg + b[2] + c


@njit(cache=True)
def decay_factor(rh, rh_ref, inv_exponent):
    """Eqs. 16-19: (RH / RH_ref)^(1/a) below RH_ref, 1 above, 0 at RH <= 0; and d/dRH.

    ``inv_exponent`` = 0 switches the decay off (factor 1 everywhere).
    """
    if inv_exponent == 0.0 or rh >= rh_ref:
        return 1.0, 0.0
    if rh <= 0.0:
        return 0.0, 0.0
    r = rh / rh_ref
    f = r ** inv_exponent
    return f, inv_exponent * f / rh


# The floor-curve arguments of the compiled kernels when the model is the half car (unused there).
NO_FLOOR = (np.zeros(2), np.zeros((4, 1)))


@dataclass(frozen=True)
class FloorCurve:
    """Quarter-car floor CzS vs ride height: scipy's cubic spline, kept as per-interval cubics."""

    rh_mm: np.ndarray     # breakpoints
    coeffs: np.ndarray    # (4, n-1), highest power first, in mm
    peak_rh_mm: float
    peak_czs_m2: float

    @classmethod
    def from_points(cls, rh_mm, czs_m2) -> "FloorCurve":
        from scipy.interpolate import CubicSpline

        spl = CubicSpline(rh_mm, czs_m2, bc_type="natural")
        fine = np.linspace(rh_mm[0], rh_mm[-1], 2001)
        k = int(np.argmax(spl(fine)))
        return cls(np.asarray(rh_mm, float), np.ascontiguousarray(spl.c), float(fine[k]), float(spl(fine[k])))

    def __call__(self, rh_mm):
        out = np.array([eval_floor(self.rh_mm, self.coeffs, float(x))[0] for x in np.ravel(rh_mm)])
        return out.reshape(np.shape(rh_mm))


@njit(cache=True)
def eval_floor(x_break, c, x):
    """Value and slope (per mm) of the floor curve; held flat beyond its ends."""
    n = x_break.shape[0]
    if x <= x_break[0]:
        x = x_break[0]
    if x >= x_break[n - 1]:
        x = x_break[n - 1]
    i = min(max(np.searchsorted(x_break, x) - 1, 0), n - 2)
    t = x - x_break[i]
    val = ((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i]
    der = (3.0 * c[0, i] * t + 2.0 * c[1, i]) * t + c[2, i]
    return val, der
