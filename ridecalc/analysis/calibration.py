"""The model made to agree with a logged run: bounded nonlinear least squares of chosen keys.

What is fitted: the model's quasi-static ride heights at each **steady** logged sample against the
logged ones. A sample is steady when the speed, smoothed over ``SMOOTH_S``, changes by at most
``STEADY_ACCEL_M_S2`` and the car moves at ``MIN_SPEED_KPH`` or more: there the car is at its
quasi-static equilibrium (no pitch or heave transient from braking or a kerb to fit), which is what
the paper's model was validated on. The model is solved once per iteration on a grid of speeds
``GRID_KPH`` apart across the used samples, as one batch, and interpolated linearly to each sample
(the ride heights are smooth in speed: the grid's error is below 1e-4 mm).

Unknowns: any numeric keys of the setup (``aero.correlation.czs_scale``, a spring rate, ...) and the
logger's offsets ``log.frh_offset_mm``, ``log.rrh_offset_mm`` (the logger reads the ride height
plus its offset). The Jacobian's columns are one batch of setups through the solver (the key moved
by a small step each; an offset's column is 1 on its axle). 95 % intervals come from the Jacobian
and the residual variance at the solution, widened by the residuals' lag-one autocorrelation (a
20 Hz logger's noise is not independent sample to sample). A key the log cannot see (moving it over
its range changes the model's ride heights by less than ``SEEN_MM`` RMS at the used samples: a
bump stop never reached, a map region never visited) is held, not fitted to noise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ridecalc.analysis import aeromaps, logs, runs, study
from ridecalc.analysis.setups import with_values
from ridecalc.errors import ConvergenceError, InputError
from ridecalc.input import keys as keymod

OFFSETS = {"log.frh_offset_mm": "frh", "log.rrh_offset_mm": "rrh"}
ALIASES = {"manoeuvre.frh_offset_mm": "log.frh_offset_mm", "manoeuvre.rrh_offset_mm": "log.rrh_offset_mm"}
OFFSET_LIMIT_MM = 100.0   # what manoeuvre.frh_offset_mm takes
SYSTEMATIC = 0.5          # residuals' lag-one autocorrelation above this: the model misses something
RANK_TOL = 1e-9           # a singular value this far under the largest: a direction the log cannot see
STEADY_ACCEL_M_S2 = 0.5
SMOOTH_S = 1.0
MIN_SPEED_KPH = 30.0
GRID_KPH = 1.0
SEEN_MM = 0.05
MIN_SAMPLES = 20
MIN_LOG_S = 10.0
CORRELATED = 0.9
OFFSET_RANGE_MM = 20.0


@dataclass
class Unknown:
    key: str
    start: float
    low: float
    high: float
    offset: str | None = None     # "frh" / "rrh" for the logger's offsets
    given: float | None = None    # the setup's value, when LO:HI leaves it out (the start is then the nearer end)


@dataclass
class Calibration:
    base: object
    run: logs.LoggedRun
    unknowns: list[Unknown]
    fitted: list[str]                 # the keys fitted (seen by the log)
    unseen: dict                      # key -> RMS change [mm] over its range (too small to fit)
    value: dict                       # key -> fitted value (unseen: the start)
    ci95: dict                        # key -> half-width of the 95 % interval (fitted keys)
    correlation: np.ndarray           # (F, F) between the fitted keys
    used: np.ndarray                  # (N,) samples used
    speed_kph: np.ndarray             # (N,) every sample's speed
    logged_mm: dict                   # axle -> (N,) as logged
    before_mm: dict                   # axle -> (N,) model + offsets at the start
    after_mm: dict                    # axle -> (N,) ... at the fit
    cost_evaluations: int = 0
    message: str = ""
    autocorrelation: float = 0.0
    setup: object = None              # the calibrated setup (its keys set; offsets in the manoeuvre)
    porpoising: dict = field(default_factory=dict)
    at_bound: list = field(default_factory=list)       # fitted keys that ended on an end of their range
    undetermined: list = field(default_factory=list)   # keys in a combination the log cannot see (no interval)

    def bin_rms(self, centres_kph, width_kph: float) -> list[tuple[float, int, dict]]:
        """Per speed bin (its lower end [kph], the used samples in it): each axle's model - log RMS
        before and after the fit [mm]."""
        out = []
        for v in centres_kph:
            lo = v - width_kph / 2
            sel = self.used & (self.speed_kph >= lo) & (self.speed_kph < lo + width_kph)
            rms = {}
            for a in self.logged_mm:
                d0 = self.before_mm[a][sel] - self.logged_mm[a][sel]
                d1 = self.after_mm[a][sel] - self.logged_mm[a][sel]
                rms[a] = (float(np.sqrt(np.mean(d0 ** 2))), float(np.sqrt(np.mean(d1 ** 2))))
            out.append((lo, int(sel.sum()), rms))
        return out

    def comparison(self, which: str) -> logs.Comparison:
        model = self.before_mm if which == "before" else self.after_mm
        sel = {a: np.where(self.used, model[a], np.nan) for a in model}
        return logs.compare(self.speed_kph, sel, self.logged_mm, self.run.file)


def steady(run: logs.LoggedRun) -> np.ndarray:
    """Samples at a steady speed (the module docstring's rule)."""
    t, v = run.t_s, run.v_m_s
    dt = np.median(np.diff(t)) if t.size > 1 else 1.0
    half = max(1, int(round(0.5 * SMOOTH_S / dt)))
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    vs = np.convolve(np.pad(v, half, mode="edge"), kernel, mode="valid")
    accel = np.gradient(vs, t)
    return (np.abs(accel) <= STEADY_ACCEL_M_S2) & (v * 3.6 >= MIN_SPEED_KPH)


def unknowns_of(base, fit: list[str]) -> list[Unknown]:
    """``KEY`` or ``KEY=LO:HI``: a setup key (default range: half to twice its value, or +-10 about
    zero) or a logger offset (default +-20 mm)."""
    data = base.model_dump()
    out = []
    for text in fit:
        if not isinstance(text, str):
            raise InputError(f"--fit {text!r}: expected a key (text), KEY or KEY=LO:HI")
        key, eq, spec = text.partition("=")
        key = ALIASES.get(key.strip(), key.strip())
        if not key:
            raise InputError(f"--fit {text!r}: expected KEY or KEY=LO:HI")
        if key in OFFSETS:
            m = base.manoeuvre
            start = float(getattr(m, f"{OFFSETS[key]}_offset_mm", 0.0) or 0.0)
            lo, hi = start - OFFSET_RANGE_MM, start + OFFSET_RANGE_MM
        else:
            if study.is_map_key(key):
                raise InputError(f"--fit {key}: a map's own keys cannot be fitted; fit aero.correlation.czs_scale, "
                                 "cds_scale or balance_shift_pct instead")
            start = keymod.number_at(data, key, f"--fit {key}")
            if isinstance(start, int):
                raise InputError(f"--fit {key}: a whole-number key cannot be fitted by least squares")
            start = float(start)
            lo, hi = (start / 2, start * 2) if start > 0 else (start * 2, start / 2) if start < 0 else (-10.0, 10.0)
        if eq:
            try:
                lo, hi = (float(x) for x in spec.split(":"))
                if not (np.isfinite([lo, hi]).all() and hi > lo):
                    raise ValueError
            except ValueError:
                raise InputError(f"--fit {text!r}: expected KEY=LO:HI with finite LO < HI") from None
        if key in OFFSETS and not -OFFSET_LIMIT_MM <= lo < hi <= OFFSET_LIMIT_MM:
            raise InputError(f"--fit {key}={lo:g}:{hi:g}: a logger's offset lies within +-{OFFSET_LIMIT_MM:g} mm")
        if key not in OFFSETS:
            for v in (lo, hi):  # the car takes each end of the range
                with_values(base, {key: v}, base.name, said="--fit at")
        given = None
        if not lo <= start <= hi:
            given, start = start, min(max(start, lo), hi)
        out.append(Unknown(key, start, lo, hi, OFFSETS.get(key), given))
    if len({u.key for u in out}) != len(out):
        raise InputError("--fit: each key once")
    return out


class _Model:
    """The model's ride heights [mm] at the used samples for many parameter vectors at once."""

    def __init__(self, base, unknowns, speed_kph, axles, maps):
        self.base, self.unknowns, self.axles, self.maps = base, unknowns, axles, maps
        self.keys = [u.key for u in unknowns if u.offset is None]
        self.cols = [i for i, u in enumerate(unknowns) if u.offset is None]
        lo, hi = float(speed_kph.min()), float(speed_kph.max())
        self.grid = np.arange(np.floor(lo / GRID_KPH) * GRID_KPH, hi + GRID_KPH, GRID_KPH)
        self.speed_kph = speed_kph
        self.solves = 0

    def heights(self, params: np.ndarray) -> np.ndarray:
        """(P, A, N) model ride heights plus each vector's offsets, for parameter vectors (P, K)."""
        params = np.atleast_2d(params)
        setups = [with_values(self.base, dict(zip(self.keys, p[self.cols])), f"{self.base.name} [{i}]", said="--fit at")
                  for i, p in enumerate(params)] if self.keys else [self.base] * len(params)
        _, res = runs.solve(setups, self.grid, self.maps)
        self.solves += 1
        bad = ~runs.usable(res)
        if bad.any():
            b, k = (int(x[0]) for x in np.nonzero(bad))
            raise ConvergenceError(f"calibrate: at {', '.join(f'{key} = {v:g}' for key, v in zip(self.keys, params[b][self.cols]))} "
                                   f"the quasi-static solve has no equilibrium at {self.grid[k]:g} kph: narrow the "
                                   "--fit range (KEY=LO:HI)")
        out = np.empty((len(params), len(self.axles), self.speed_kph.size))
        for j, a in enumerate(self.axles):
            rh = res[a] / 1e-3
            for i in range(len(params)):
                out[i, j] = np.interp(self.speed_kph, self.grid, rh[i])
            for k, u in enumerate(self.unknowns):
                if u.offset == a:
                    out[:, j] += params[:, k][:, None]
        return out


UNIT_SLIP = 10.0  # a channel this many times off what the car can do is in another unit than it says


def check_units(base, run: logs.LoggedRun) -> None:
    """A unit error before any fit: ride heights that cannot be millimetres for this car (every
    sample below a tenth of its static height: a log in metres labelled mm) and speeds that cannot
    be in their unit (beyond the car's top speed by far: km/h labelled m/s). Names the channel."""
    m = base.manoeuvre
    for axle, values, static in (("frh", run.frh_mm, base.static_ride_height_mm.front),
                                 ("rrh", run.rrh_mm, base.static_ride_height_mm.rear)):
        if values is None or not np.isfinite(values).any():
            continue
        top = float(np.nanmax(np.abs(values)))
        if top < static / UNIT_SLIP:
            raise InputError(f"{run.file}: channel {getattr(m, axle, None) or axle!r} ({axle.upper()}) reads at most "
                             f"{top:.3g} mm, below a tenth of the car's static {axle.upper()} {static:g} mm: its "
                             "values cannot be millimetres for this car (a log in metres labelled mm?); give its "
                             "unit as it is (m) in the log's units row")
    fastest = float(np.nanmax(run.v_m_s)) * 3.6 if np.isfinite(run.v_m_s).any() else 0.0
    if fastest > 2.0 * max(base.top_speed_kph, 1.0):
        raise InputError(f"{run.file}: channel {getattr(m, 'speed', None) or 'speed'!r} (speed) reads up to "
                         f"{fastest:.0f} kph, over twice the car's top speed {base.top_speed_kph:g} kph: its values "
                         "cannot be in the unit the log gives (km/h labelled m/s?); give its unit as it is")


def not_determined(c: Calibration) -> list[str]:
    """Why a fit determined too little to be written as a setup: a key that ended on an end of its
    range, a combination of keys the log cannot tell apart, no key fitted at all (empty: none)."""
    out = [f"{k} ended at an end of its range" for k in c.at_bound]
    out += [f"{k} is undetermined (the log cannot tell it from the other keys)" for k in c.undetermined]
    if not c.fitted:
        out.append("no key was fitted: the log cannot see any of them (" + ", ".join(c.unseen) + ")")
    return out


def calibrate(base, run: logs.LoggedRun, fit: list[str], progress=None) -> Calibration:
    """Fit ``fit`` (keys, ``KEY=LO:HI``) to the logged ride heights (module docstring)."""

    tick = progress or (lambda stage, frac: None)
    axles, unknowns = _checked(base, run, fit)
    logged, speed, used = _samples(base, run, unknowns, axles)
    y = np.concatenate([logged[a][used] for a in axles])
    lo = np.array([u.low for u in unknowns])
    hi = np.array([u.high for u in unknowns])
    x0 = np.array([u.start for u in unknowns])
    columns = _Columns(_Model(base, unknowns, speed[used], axles, aeromaps.load(base)), unknowns, axles,
                       int(used.sum()), 1e-4 * (hi - lo))
    tick("what the log can see", 0.05)
    everything = list(range(len(unknowns)))
    h0, j0 = columns(x0, everything)
    rms_change = np.sqrt(np.mean((j0 * (0.5 * (hi - lo))[None, :]) ** 2, axis=0))
    free = [k for k in everything if rms_change[k] >= SEEN_MM]
    unseen = {unknowns[k].key: float(rms_change[k]) for k in everything if k not in free}
    tick("fitting", 0.2)
    x, message, nfev = _least_squares(columns, x0, free, y, lo, hi)
    tick("intervals", 0.9)
    h1, j1 = columns(x, free) if free else (h0, np.zeros((h0.size, 0)))
    spread = _Spread(speed.size, used, axles)
    ci, corr, rho, undetermined = _intervals(h1 - y, j1, free, unknowns, len(axles), (hi - lo)[free])
    fitted = [unknowns[k].key for k in free]
    c = Calibration(base=base, run=run, unknowns=unknowns, fitted=fitted, unseen=unseen,
                    value={u.key: float(v) for u, v in zip(unknowns, x)}, ci95=ci, correlation=corr, used=used,
                    speed_kph=speed, logged_mm=logged, before_mm=spread(h0), after_mm=spread(h1),
                    cost_evaluations=nfev, message=str(message), autocorrelation=rho,
                    setup=_calibrated(base, unknowns, x, fitted))
    c.at_bound = [unknowns[k].key for k in free if min(x[k] - lo[k], hi[k] - x[k]) <= 1e-3 * (hi[k] - lo[k])]
    c.undetermined = undetermined
    return c


def _checked(base, run: logs.LoggedRun, fit: list[str]) -> tuple[list[str], list[Unknown]]:
    """The log's ride-height axles and the unknowns of ``fit``, once the log and the keys were
    found fit to calibrate with (an InputError saying why not)."""
    if not fit:
        raise InputError("calibrate: give at least one --fit KEY (e.g. aero.correlation.czs_scale, "
                         "log.frh_offset_mm)")
    if not run.has_ride_heights:
        raise InputError(f"{run.file}: the log has no ride-height channel (give manoeuvre.frh / rrh, or --frh/--rrh)")
    if run.t_s[-1] - run.t_s[0] < MIN_LOG_S:
        raise InputError(f"{run.file}: the log lasts {run.t_s[-1] - run.t_s[0]:.1f} s; calibrating needs "
                         f"{MIN_LOG_S:g} s or more")
    check_units(base, run)
    axles = [a for a in ("frh", "rrh") if getattr(run, f"{a}_mm") is not None]
    unknowns = unknowns_of(base, fit)
    for u in unknowns:
        if u.offset is not None and u.offset not in axles:
            raise InputError(f"--fit {u.key}: the log has no {u.offset.upper()} channel")
    return axles, unknowns


def _samples(base, run: logs.LoggedRun, unknowns: list[Unknown], axles: list[str]):
    """The logged ride heights (an offset not fitted taken off: the manoeuvre's, known), every
    sample's speed [kph] and which samples the fit uses (steady, every ride height logged)."""
    fitted_offsets = {u.offset for u in unknowns if u.offset}
    known = {a: 0.0 if a in fitted_offsets else float(getattr(base.manoeuvre, f"{a}_offset_mm", 0.0) or 0.0)
             for a in axles}
    logged = {a: getattr(run, f"{a}_mm") - known[a] for a in axles}
    speed = run.v_m_s * 3.6
    used = steady(run)
    for a in axles:
        used &= np.isfinite(logged[a])
    if used.sum() < MIN_SAMPLES:
        raise InputError(f"{run.file}: {int(used.sum())} steady samples (speed held within "
                         f"{STEADY_ACCEL_M_S2:g} m/s^2 over {SMOOTH_S:g} s, at {MIN_SPEED_KPH:g} kph or more, with "
                         f"every ride height logged); calibrating needs {MIN_SAMPLES} or more")
    return logged, speed, used


class _Columns:
    """The model's ride heights at the used samples for unknowns ``x`` and the Jacobian's columns of
    the ``free`` ones: one batch (an offset's column is 1 on its axle)."""

    def __init__(self, model, unknowns, axles, n_used: int, steps: np.ndarray):
        self.model, self.unknowns, self.axles, self.n, self.steps = model, unknowns, axles, n_used, steps

    def __call__(self, x, free):
        u, steps = self.unknowns, self.steps
        pts = [x] + [x + steps[k] * np.eye(len(x))[k] for k in free if u[k].offset is None]
        h = self.model.heights(np.array(pts)).reshape(len(pts), -1)
        jac = np.zeros((h.shape[1], len(free)))
        it = iter(range(1, len(pts)))
        for c, k in enumerate(free):
            if u[k].offset is None:
                jac[:, c] = (h[next(it)] - h[0]) / steps[k]
            else:
                j = self.axles.index(u[k].offset)
                jac[j * self.n:(j + 1) * self.n, c] = 1.0
        return h[0], jac


def _least_squares(columns: _Columns, x0, free, y, lo, hi):
    """scipy's bounded least squares of the free unknowns (the others at their start): the values,
    scipy's message and its evaluations."""
    from scipy.optimize import least_squares

    x = x0.copy()
    if not free:
        return x, "nothing to fit: the log sees none of the keys", 0
    memo = {}

    def at(z):
        full = x0.copy()
        full[free] = z
        key = full.tobytes()
        if key not in memo:
            memo.clear()
            memo[key] = columns(full, free)
        return memo[key]

    sol = least_squares(lambda z: at(z)[0] - y, x0[free], jac=lambda z: at(z)[1], bounds=(lo[free], hi[free]),
                        x_scale="jac", method="trf", xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=100)
    x[free] = sol.x
    return x, sol.message, int(sol.nfev)


def _intervals(r, j1, free, unknowns, n_axles: int, span):
    """95 % intervals of the free unknowns from the Jacobian and the residual variance widened by the
    residuals' lag-one autocorrelation, their correlation matrix, that autocorrelation, and the
    keys in a direction the log cannot see (no interval: undetermined)."""
    m, n = r.size, len(free)
    ci, corr, rho, undetermined = {}, np.zeros((n, n)), 0.0, []
    if not n:
        return ci, corr, rho, undetermined
    n_each = m // n_axles
    rs = [r[j * n_each:(j + 1) * n_each] for j in range(n_axles)]
    num = sum(float(np.dot(q[1:] - q.mean(), q[:-1] - q.mean())) for q in rs)
    den = sum(float(np.dot(q - q.mean(), q - q.mean())) for q in rs)
    rho = max(0.0, num / den) if den > 0 else 0.0
    s2 = float(r @ r) / max(m - n, 1) * (1 + rho) / (1 - rho) if rho < 1 else np.inf
    sv, vt = np.linalg.svd(j1 * span[None, :], full_matrices=False)[1:]
    null = sv < RANK_TOL * sv.max() if sv.size else np.zeros(0, bool)
    cov = np.linalg.pinv(j1.T @ j1) * s2
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = cov / np.outer(np.where(sd > 0, sd, 1.0), np.where(sd > 0, sd, 1.0))
    blind = np.zeros(n, bool)
    for row in vt[null]:
        blind |= np.abs(row) > 1e-3
    for c, k in enumerate(free):
        ci[unknowns[k].key] = float("inf") if blind[c] else float(1.96 * sd[c])
        if blind[c]:
            undetermined.append(unknowns[k].key)
    return ci, corr, rho, undetermined


class _Spread:
    """Model heights at the used samples back onto every sample of the log (NaN where unused)."""

    def __init__(self, n_all: int, used, axles):
        self.n_all, self.used, self.axles = n_all, used, axles

    def __call__(self, h) -> dict:
        out = {}
        for j, a in enumerate(self.axles):
            full = np.full(self.n_all, np.nan)
            full[self.used] = h.reshape(len(self.axles), -1)[j]
            out[a] = full
        return out


def _calibrated(base, unknowns, x, fitted: list[str]):
    """The setup with the fitted keys set (offsets into the log manoeuvre, when it is the setup's)."""
    keys = [u.key for u in unknowns if u.key in fitted and u.offset is None]
    vals = [v for u, v in zip(unknowns, x) if u.key in fitted and u.offset is None]
    s = with_values(base, dict(zip(keys, vals)), f"{base.name}, calibrated") if keys else \
        base.model_copy(update={"name": f"{base.name}, calibrated"})
    offs = {f"{u.offset}_offset_mm": float(v) for u, v in zip(unknowns, x) if u.key in fitted and u.offset}
    if offs and s.manoeuvre.type == "log":
        s = s.model_copy(update={"manoeuvre": s.manoeuvre.model_copy(update=offs)})
    return s


def straight_line_speeds(holds_kph=(80, 120, 160, 200, 240, 270), hold_s: float = 8.0, ramp_m_s2: float = 3.0,
                         start_kph: float = 40.0, hz: float = 20.0, repeat: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """An aero test's speed program (t [s], speed [kph]): from ``start_kph``, each hold of
    ``hold_s`` reached at ``ramp_m_s2``, then back down; ``repeat`` times over."""
    pts_t, pts_v, t = [0.0], [start_kph], 0.0
    for _ in range(repeat):
        for v in list(holds_kph) + [start_kph]:
            t += abs(v - pts_v[-1]) / 3.6 / ramp_m_s2
            pts_t.append(t)
            pts_v.append(v)
            t += hold_s
            pts_t.append(t)
            pts_v.append(v)
    ts = np.arange(0.0, pts_t[-1], 1.0 / hz)
    return ts, np.interp(ts, pts_t, pts_v)


def synthetic_run(truth_setup, t_s: np.ndarray, speed_kph: np.ndarray, frh_offset_mm: float = 0.0,
                  rrh_offset_mm: float = 0.0, noise_mm: float = 0.3, seed: int = 0) -> dict:
    """A logged run made from the model: the quasi-static ride heights of ``truth_setup`` at each
    sample's speed, plus the logger's offsets and white noise of ``noise_mm`` (a known truth to
    calibrate against). Returns the channels: t_s, speed_kph, frh_mm, rrh_mm."""

    maps = aeromaps.load(truth_setup)
    grid = np.arange(np.floor(speed_kph.min()), speed_kph.max() + GRID_KPH, GRID_KPH)
    _, res = runs.solve([truth_setup], grid, maps)
    runs.check_converged(res, [truth_setup])
    rng = np.random.default_rng(seed)
    out = {"t_s": t_s, "speed_kph": speed_kph}
    for a, off in (("frh", frh_offset_mm), ("rrh", rrh_offset_mm)):
        out[f"{a}_mm"] = np.interp(speed_kph, grid, res[a][0] / 1e-3) + off + rng.normal(0.0, noise_mm, t_s.size)
    return out


# --- porpoising ----------------------------------------------------------------------------------
PORPOISING_KEYS = ("aero.decay.exponent", "aero.unsteady.time_constant_s")
ONSET_SCALE_KPH = 5.0     # a residual of 5 kph of onset weighs as much as one of FREQ_SCALE_HZ
FREQ_SCALE_HZ = 0.25
GRID_N = 7                # points per key of each of the search's grids
GRID_LEVELS = 3           # the ranges, then a cell either side of the best, twice
TREND_S = 1.0             # the logged ride heights' slow trend: their running mean over this


def logged_verdict(run: logs.LoggedRun, setup):
    """The project's detector (:func:`ridecalc.analysis.porpoising.detect`) on the logged ride
    heights: pitch from them and the wheelbase, the slow trend their running mean over TREND_S; no
    acceleration, plank or tyre channel (those criteria stay silent)."""
    from ridecalc.analysis import porpoising

    t, v = run.t_s, run.v_m_s * 3.6
    f = run.frh_mm if run.frh_mm is not None else run.rrh_mm
    r = run.rrh_mm if run.rrh_mm is not None else run.frh_mm
    ok = np.isfinite(f) & np.isfinite(r)
    t, v, f, r = t[ok], v[ok], f[ok], r[ok]
    pitch = np.degrees(np.arctan2((r - f) * 1e-3, setup.wheelbase_m))
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(TREND_S / dt)))
    kernel = np.ones(n) / n

    def slow(x):
        return np.convolve(np.pad(x, (n // 2, n - 1 - n // 2), mode="edge"), kernel, mode="valid")

    trend = np.stack([slow(f), slow(r), slow(pitch)])
    zeros = np.zeros_like(t)
    return porpoising.detect(t, v, f, r, pitch, zeros, trend, zeros, np.full_like(t, 1e4), np.full_like(t, 1e4),
                             porpoising.Thresholds.of(setup.porpoising))


def _model_verdicts(setups, maps, run: logs.LoggedRun):
    """The time-domain runs driven by the log's speed, judged like the log: their ride heights at
    the logged samples through :func:`logged_verdict` (the same detector on the same signals)."""
    out = runs.simulate(setups, maps, seeds=1)
    sim = out.sim
    verdicts = []
    for b, s in enumerate(setups):
        at = {a: np.interp(run.t_s, sim.t_s, sim[a][b] / 1e-3) for a in ("frh", "rrh")}
        model = logs.LoggedRun(run.file, run.kind, run.t_s, run.v_m_s, at["frh"], at["rrh"])
        verdicts.append(logged_verdict(model, s))
    return verdicts


def _cost(verdicts, onset_kph: float, freq_hz: float, no_onset_kph: float) -> np.ndarray:
    """Each run's miss of the logged onset and frequency (no onset: taken at ``no_onset_kph``)."""
    on = np.array([v.onset_kph if v.porpoising else no_onset_kph for v in verdicts])
    hz = np.array([v.freq_hz if v.porpoising and np.isfinite(v.freq_hz) else 0.0 for v in verdicts])
    return np.hypot((on - onset_kph) / ONSET_SCALE_KPH, (hz - freq_hz) / FREQ_SCALE_HZ)


def _porpoising_log(base, run: logs.LoggedRun, keys: list[str]):
    """The log's own porpoising verdict, once the log and the keys were found fit for an onset's
    calibration (an InputError saying why not)."""
    if not 1 <= len(keys) <= 2:
        raise InputError("--porpoising fits one or two keys")
    for k in keys:
        if ALIASES.get(str(k).partition("=")[0].strip(), str(k).partition("=")[0].strip()) in OFFSETS:
            raise InputError(f"--porpoising --fit {k}: a logger's offset does not move the onset; fit it without "
                             "--porpoising")
    if run.t_s[-1] - run.t_s[0] < MIN_LOG_S:
        raise InputError(f"{run.file}: the log lasts {run.t_s[-1] - run.t_s[0]:.1f} s; calibrating needs "
                         f"{MIN_LOG_S:g} s or more")
    check_units(base, run)
    for name, x in (("front", run.frh_mm), ("rear", run.rrh_mm)):
        if x is not None and np.isfinite(x).sum() < MIN_SAMPLES:
            raise InputError(f"{run.file}: the {name} ride height has {int(np.isfinite(x).sum())} numbers; "
                             f"the detector needs {MIN_SAMPLES} or more")
    if not run.has_ride_heights:
        raise InputError(f"{run.file}: the log has no ride-height channel (give manoeuvre.frh / rrh, or --frh/--rrh)")
    logged = logged_verdict(run, base)
    if not logged.porpoising:
        raise InputError(f"{run.file}: the log does not porpoise by the project's detector (ride heights "
                         f"{base.porpoising.rh_pp_mm:g} mm peak to peak for {base.porpoising.cycles} growing cycles): "
                         "nothing to calibrate the onset to")
    return logged


def porpoising_fit(base, run: logs.LoggedRun, keys=PORPOISING_KEYS, progress=None) -> dict:
    """Fit up to two keys (default the decay exponent and the aero lag) so that the time-domain run
    driven by the log's speed porpoises from the logged onset at the logged frequency, judged by
    the same detector as the log: GRID_LEVELS grids of GRID_N x GRID_N setups (the ranges, then a
    cell either side of the best, twice), each one batch, the best point kept. Returns the logged, starting and fitted onset [kph] and frequency [Hz],
    the fitted values and the fitted car's margin at its top speed (both analyses)."""

    tick = progress or (lambda stage, frac: None)
    keys = list(keys)
    logged = _porpoising_log(base, run, keys)
    unknowns = unknowns_of(base, keys)
    keys = [u.key for u in unknowns]   # without their =LO:HI
    maps = aeromaps.load(base)
    top = float(run.v_m_s.max() * 3.6)
    no_onset = top + 20.0
    lo = np.array([u.low for u in unknowns])
    hi = np.array([u.high for u in unknowns])
    start = np.array([u.start for u in unknowns])
    v0 = _model_verdicts([base], maps, run)[0]

    def batch(points):
        setups = [with_values(base, dict(zip(keys, p)), f"{base.name} [{i}]") for i, p in enumerate(points)]
        return _cost(_model_verdicts(setups, maps, run), logged.onset_kph, logged.freq_hz, no_onset), setups

    axes = [np.linspace(a, b, GRID_N) for a, b in zip(lo, hi)]
    best, best_cost = start, float(_cost([v0], logged.onset_kph, logged.freq_hz, no_onset)[0])
    tried, costs = [start], [best_cost]
    for level in range(GRID_LEVELS):
        tick(f"porpoising: grid {level + 1} of {GRID_LEVELS}", 0.1 + 0.8 * level / GRID_LEVELS)
        pts = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(keys), -1).T
        cost, _ = batch(pts)
        tried += list(pts)
        costs += list(cost)
        k = int(np.argmin(cost))
        if cost[k] < best_cost:
            best, best_cost = pts[k], float(cost[k])
        width = [(b - a) / (GRID_N - 1) for a, b in zip(lo, hi)]
        axes = [np.linspace(max(l0, c - w), min(h0, c + w), GRID_N) for c, w, l0, h0 in zip(best, width, lo, hi)]
        lo = np.array([ax[0] for ax in axes])
        hi = np.array([ax[-1] for ax in axes])
    # every point tried that fits within the detector's resolution (a miss of 5 kph or 0.25 Hz more
    # than the best): the range of each key over them is what this log can tell
    tried, costs = np.array(tried), np.array(costs)
    near = tried[costs <= best_cost + 1.0]
    ranges = {k: (float(near[:, j].min()), float(near[:, j].max())) for j, k in enumerate(keys)}
    fitted = with_values(base, dict(zip(keys, best)), f"{base.name}, calibrated")
    v1 = _model_verdicts([fitted], maps, run)[0]
    st, _ = runs.stability_of([fitted], np.arange(0.0, base.top_speed_kph + 40.0 + 1e-9, 2.5), maps,
                              bottoming_ends=True)
    onset = float(np.fmin(np.fmin(st.onset_kph[0], st.divergence_kph[0]), v1.onset_kph if v1.porpoising else np.nan))
    return {"keys": keys, "start": {k: float(x) for k, x in zip(keys, start)},
            "value": {k: float(x) for k, x in zip(keys, best)},
            "logged": {"onset_kph": float(logged.onset_kph), "freq_hz": float(logged.freq_hz)},
            "before": {"onset_kph": float(v0.onset_kph) if v0.porpoising else None,
                       "freq_hz": float(v0.freq_hz) if v0.porpoising else None},
            "after": {"onset_kph": float(v1.onset_kph) if v1.porpoising else None,
                      "freq_hz": float(v1.freq_hz) if v1.porpoising else None},
            "margin_kph": (onset - base.top_speed_kph) if np.isfinite(onset) else None,
            "margin_note": (f"no onset up to {base.top_speed_kph + 40:g} kph" if not np.isfinite(onset) else
                            f"onset {onset:.0f} kph against the top speed {base.top_speed_kph:g}"),
            "cost": best_cost, "equally_good": ranges, "setup": fitted,
            "unresolved": [k for k, (a, b) in ranges.items() if b - a > 0.2 * max(abs(x) for x in (a, b))]}
