"""Aero maps, their fits, the decay functions and the unsteady lag.

Every fitted map, whatever the method, becomes a grid of bicubic patches: cell (i, j) holds 16
coefficients ``a[p, q]`` of ``sum a_pq u^p v^q`` with ``u = (FRH - x_i) / hx`` and
``v = (RRH - y_j) / hy`` (FRH, RRH in mm). The Eq. 2 polynomial is one patch over the whole
domain (extrapolated outside it), linear interpolation is bilinear patches, cubic interpolation is
scipy's bicubic interpolating spline written patch by patch, and a radial-basis-function fit of
scattered (noisy) points is sampled on a fine grid and written the same way. One compiled
evaluator serves the quasi-static solver and the time-domain kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ridecalc.errors import InputError
from ridecalc.input.mapfile import MapData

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
        """Values (and per-mm slopes) at any array of points: numpy, the same operations in the
        same order as the compiled :func:`eval_surface`, so the same bits (tested), with nothing to
        compile for a command that only reads a map."""
        f, r = np.broadcast_arrays(np.asarray(frh_mm, dtype=float), np.asarray(rrh_mm, dtype=float))
        xe, ye = self.x_edges, self.y_edges
        x, y = f.ravel(), r.ravel()
        i = np.clip(np.searchsorted(xe, x) - 1, 0, xe.size - 2)
        j = np.clip(np.searchsorted(ye, y) - 1, 0, ye.size - 2)
        hx, hy = xe[i + 1] - xe[i], ye[j + 1] - ye[j]
        u, v = (x - xe[i]) / hx, (y - ye[j]) / hy
        one, zero = np.ones_like(u), np.zeros_like(u)
        pu, dpu = (one, u, u * u, u * u * u), (zero, one, 2.0 * u, 3.0 * u * u)
        pv, dpv = (one, v, v * v, v * v * v), (zero, one, 2.0 * v, 3.0 * v * v)
        c = self.coeffs[i, j]
        val, du, dv = np.zeros_like(u), np.zeros_like(u), np.zeros_like(u)
        for p in range(4):
            for q in range(4):
                a = c[:, p, q]
                val = val + a * pu[p] * pv[q]
                if derivatives:
                    du = du + a * dpu[p] * pv[q]
                    dv = dv + a * pu[p] * dpv[q]
        if not derivatives:
            return val.reshape(f.shape)
        return val.reshape(f.shape), (du / hx).reshape(f.shape), (dv / hy).reshape(f.shape)

    def inside(self, frh_mm, rrh_mm):
        x0, x1, y0, y1 = self.domain
        return (frh_mm >= x0) & (frh_mm <= x1) & (rrh_mm >= y0) & (rrh_mm <= y1)


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, inline="always", error_model="numpy")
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
    a = _eq2_design(data)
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


def _full_grid(data: MapData):
    if data.grid is None:
        raise InputError(f"{data.file}: cubic and linear interpolation need a grid map; "
                         "scattered points take fit: polynomial")
    fa, ra, v = data.grid
    v = v.copy()
    hole = ~np.isfinite(v)
    if hole.any():  # filled from the Eq. 2 fit of the same map, and reported as missing
        ff, rr = np.meshgrid(fa, ra, indexing="ij")
        v[hole] = fit_polynomial(data)(ff[hole], rr[hole])
    return fa, ra, v


def fit_linear(data: MapData) -> Surface:
    fa, ra, v = _full_grid(data)
    c = np.zeros((len(fa) - 1, len(ra) - 1, 4, 4))
    c[:, :, 0, 0] = v[:-1, :-1]
    c[:, :, 1, 0] = v[1:, :-1] - v[:-1, :-1]
    c[:, :, 0, 1] = v[:-1, 1:] - v[:-1, :-1]
    c[:, :, 1, 1] = v[1:, 1:] - v[1:, :-1] - v[:-1, 1:] + v[:-1, :-1]
    return Surface(fa, ra, c, "linear", _domain(data), np.zeros(data.values.size))


_HERMITE = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [-3, 3, -2, -1], [2, -2, 1, 1]])


def _patches(fa, ra, v) -> np.ndarray:
    """scipy's bicubic interpolating spline through a full grid, rewritten exactly as Hermite
    patches per cell."""
    from scipy.interpolate import RectBivariateSpline  # lazy: only these fits need it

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
    return c


def fit_cubic(data: MapData) -> Surface:
    """scipy's bicubic interpolating spline through the grid."""
    fa, ra, v = _full_grid(data)
    if len(fa) < 4 or len(ra) < 4:
        raise InputError(f"{data.file}: cubic interpolation needs at least 4 FRH and 4 RRH values")
    return Surface(fa, ra, _patches(fa, ra, v), "cubic", _domain(data), np.zeros(data.values.size))


RBF_KERNELS = ("thin_plate_spline", "cubic", "quintic", "linear")  # scale-free: no shape parameter
RBF_GRID_NODES = 41  # per axis: the fitted function is sampled on this grid and kept as patches


@dataclass(frozen=True)
class FitChoice:
    """How a map is fitted: the method, and for ``rbf`` the kernel and the smoothing (on ride
    heights scaled to the unit square of the data's domain, so it does not depend on units)."""

    method: str = "polynomial"
    kernel: str = "thin_plate_spline"
    smoothing: float = 0.1

    @classmethod
    def of(cls, choice: "FitChoice | str | None") -> "FitChoice":
        return choice if isinstance(choice, FitChoice) else cls(choice or "polynomial")


def _unit_square(data: MapData):
    x0, x1, y0, y1 = _domain(data)
    hx, hy = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
    return lambda f, r: np.column_stack([(np.ravel(f) - x0) / hx, (np.ravel(r) - y0) / hy])


def _eq2_design(data: MapData) -> np.ndarray:
    """The Eq. 2 monomials of every point, on ride heights scaled to the data's unit square."""
    uv = _unit_square(data)(data.frh_mm, data.rrh_mm)
    return np.column_stack([uv[:, 0] ** p * uv[:, 1] ** q for p, q in EQ2_POWERS])


def _rbf(data: MapData, choice: FitChoice, keep=slice(None)):
    from scipy.interpolate import RBFInterpolator  # lazy: only this fit needs it

    scale = _unit_square(data)
    if choice.smoothing == 0:  # interpolating: one value per point, so no point may be given twice
        pts = np.column_stack([data.frh_mm[keep], data.rrh_mm[keep]])
        _, first, count = np.unique(pts, axis=0, return_index=True, return_counts=True)
        if (count > 1).any():
            f, r = pts[first[np.argmax(count > 1)]]
            raise InputError(f"{data.file}: the point FRH {f:g}, RRH {r:g} mm is given {count.max()} times; an rbf fit "
                             "with smoothing 0 passes through every point and cannot take two values at one: give "
                             "smoothing > 0 (e.g. --smoothing 0.1) or average the repeats")
    fun = RBFInterpolator(scale(data.frh_mm[keep], data.rrh_mm[keep]), data.values[keep],
                          kernel=choice.kernel, smoothing=choice.smoothing)
    return lambda f, r: fun(scale(f, r))


def fit_rbf(data: MapData, choice: "FitChoice | None" = None) -> Surface:
    """scipy's radial-basis-function interpolator with smoothing over scattered points, sampled on
    a 41 x 41 grid over the data's domain and kept as bicubic patches (within 2e-4 of the RBF
    itself on the bundled scan, a hundredth of its noise). Outside the domain the edge patches extend."""
    choice = choice or FitChoice("rbf")
    if data.values.size < 10:
        raise InputError(f"{data.file}: the rbf fit needs at least 10 points (found {data.values.size})")
    x0, x1, y0, y1 = _domain(data)
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"{data.file}: the points do not span both FRH and RRH")
    try:
        fun = _rbf(data, choice)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise InputError(f"{data.file}: the rbf fit fails on these points ({exc})") from None
    fa, ra = np.linspace(x0, x1, RBF_GRID_NODES), np.linspace(y0, y1, RBF_GRID_NODES)
    ff, rr = np.meshgrid(fa, ra, indexing="ij")
    v = fun(ff, rr).reshape(ff.shape)
    surf = Surface(fa, ra, _patches(fa, ra, v), "rbf", (x0, x1, y0, y1))
    return Surface(fa, ra, surf.coeffs, "rbf", surf.domain, data.values - surf(data.frh_mm, data.rrh_mm))


HELD_OUT_LOO_MAX = 300  # points: leave-one-out up to this many, 10-fold beyond
HELD_OUT_FOLDS = 10


def held_out(data: MapData, choice: "FitChoice | str") -> tuple[np.ndarray, str] | None:
    """Each point's error when the fit is made without it: leave-one-out (exact, from the hat
    matrix, for the Eq. 2 polynomial; refitted for rbf up to 300 points, else 10 folds in a fixed
    order). None for the grid interpolations, which pass through every point by construction."""
    choice = FitChoice.of(choice)
    n = data.values.size
    if choice.method in ("polynomial", "rbf") and n <= len(EQ2_POWERS):
        raise InputError(f"{data.file}: {n} points: too few to leave any out of a {choice.method} fit")
    if choice.method == "polynomial":
        a = _eq2_design(data)
        hat = a @ np.linalg.pinv(a)
        return (data.values - hat @ data.values) / (1.0 - np.diag(hat)), "leave-one-out"
    if choice.method != "rbf":
        return None
    loo = n <= HELD_OUT_LOO_MAX
    folds = np.arange(n) if loo else np.random.default_rng(0).permutation(n) % HELD_OUT_FOLDS
    err = np.empty(n)
    for k in np.unique(folds):
        out = folds == k
        fun = _rbf(data, choice, ~out)
        err[out] = data.values[out] - fun(data.frh_mm[out], data.rrh_mm[out])
    return err, "leave-one-out" if loo else f"{HELD_OUT_FOLDS}-fold"


FITS = ("polynomial", "cubic", "linear", "rbf")


def fit(data: MapData, choice: "FitChoice | str") -> Surface:
    choice = FitChoice.of(choice)
    if choice.method == "rbf":
        return fit_rbf(data, choice)
    return {"polynomial": fit_polynomial, "cubic": fit_cubic, "linear": fit_linear}[choice.method](data)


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


@njit(cache=True, inline="always", error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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
