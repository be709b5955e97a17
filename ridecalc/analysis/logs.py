"""A logged run as a manoeuvre, and the model set against what the logger saw.

The speed (and the ride heights, when the log has them) come from named channels of a logger
export (:func:`ridecalc.input.mapfile.read_log`), each converted from the unit its units row gives. A log
versus distance becomes a log versus time by ``dt = ds / v``. The model is compared per speed bin:
the mean logged ride height, the mean model ride height at the same samples and their difference,
and the RMS difference over every sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ridecalc.errors import InputError
from ridecalc.input.config import MAX_DURATION_S
from ridecalc.input.mapfile import LogFile, read_log

SPEED_M_S = {"km/h": 1 / 3.6, "kph": 1 / 3.6, "kmh": 1 / 3.6, "kmph": 1 / 3.6, "m/s": 1.0, "mps": 1.0,
             "mph": 0.44704}
TIME_S = {"s": 1.0, "sec": 1.0, "ms": 1e-3}
DISTANCE_M = {"m": 1.0, "km": 1e3}
HEIGHT_MM = {"mm": 1.0, "m": 1e3, "cm": 10.0, "in": 25.4}
BIN_KPH = 20.0
MIN_DISTANCE_SPEED_M_S = 1.0  # a log versus distance needs the car moving to give time
MAX_SPEED_M_S = 1000 / 3.6    # no car logs more (a unit slip: m/s read as km/h, mm as m)
MAX_RH_MM = 1000.0


@dataclass(frozen=True)
class LoggedRun:
    """A logged run in SI time and speed, ride heights in mm (None when not logged)."""

    file: str
    kind: str
    t_s: np.ndarray
    v_m_s: np.ndarray
    frh_mm: np.ndarray | None
    rrh_mm: np.ndarray | None

    @property
    def has_ride_heights(self) -> bool:
        return self.frh_mm is not None or self.rrh_mm is not None


def _converted(log: LogFile, name: str, what: str, units: dict) -> np.ndarray:
    values, unit = log.column(name, what)
    key = unit.strip().lower()
    if key not in units:
        raise InputError(f"{log.file}:{log.header_line + 1}: channel {name!r} ({what}) is in {unit!r}; "
                         f"expected one of {', '.join(units)}")
    return values * units[key]


def load(m) -> LoggedRun:
    """The setup's ``manoeuvre: {type: log, file, speed, [time | distance], [frh], [rrh]}``."""
    log = read_log(m.file, channels=[m.speed, m.time, m.distance, m.frh, m.rrh])  # only these, column-wise
    v = _converted(log, m.speed, "speed", SPEED_M_S)
    first = log.channels[0].strip().lower()
    if m.distance is not None or (m.time is None and first == "distance"):
        s = _converted(log, m.distance or log.channels[0], "distance", DISTANCE_M)
        ok = np.isfinite(s) & np.isfinite(v)
        if (v[ok] < MIN_DISTANCE_SPEED_M_S).any():
            raise InputError(f"{log.file}: a log versus distance needs the car moving (speed >= "
                             f"{MIN_DISTANCE_SPEED_M_S:g} m/s) to give time; start the export where it rolls")
        ds = np.diff(s[ok])
        vm = 0.5 * (v[ok][1:] + v[ok][:-1])
        t = np.full(s.size, np.nan)
        t[ok] = np.concatenate([[0.0], np.cumsum(ds / vm)])
    else:
        t = _converted(log, m.time or log.channels[0], "time", TIME_S)
    # the logger's offsets (manoeuvre.frh_offset_mm, what ridecalc calibrate fits) taken off
    frh = _converted(log, m.frh, "front ride height", HEIGHT_MM) - m.frh_offset_mm if m.frh else None
    rrh = _converted(log, m.rrh, "rear ride height", HEIGHT_MM) - m.rrh_offset_mm if m.rrh else None
    for name, x, limit in (("speed", v, MAX_SPEED_M_S), ("front ride height", frh, MAX_RH_MM),
                           ("rear ride height", rrh, MAX_RH_MM)):
        if x is not None and np.any(np.abs(x[np.isfinite(x)]) > limit):
            bad = float(np.nanmax(np.abs(x)))
            raise InputError(f"{log.file}: the {name} reaches {bad:.4g} ({'m/s' if name == 'speed' else 'mm'} after "
                             f"its unit), more than any car: check the channel and its unit (at most {limit:g})")
    keep = np.isfinite(t) & np.isfinite(v)
    if keep.sum() < 2:
        raise InputError(f"{log.file}: fewer than two samples with both time and speed")
    t, v = t[keep], v[keep]
    if (np.diff(t) <= 0).any():
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise InputError(f"{log.file}: time must increase (sample {k + 2} at {t[k + 1]:g} s after {t[k]:g} s)")
    if (v < 0).any():
        raise InputError(f"{log.file}: speed must not be negative")
    if t[-1] - t[0] > MAX_DURATION_S:
        raise InputError(f"{log.file}: the log lasts {t[-1] - t[0]:.0f} s, more than one run's {MAX_DURATION_S:g} s: "
                         "export the stretch to simulate (a lap, a straight)")
    return LoggedRun(log.file, log.kind, t - t[0], v, None if frh is None else frh[keep],
                     None if rrh is None else rrh[keep])


@dataclass(frozen=True)
class Comparison:
    """Model minus log per speed bin and overall, per axle (FRH, RRH) where logged."""

    bins_kph: np.ndarray          # bin centres
    samples: np.ndarray           # per bin
    logged_mm: dict               # axle -> per-bin mean
    model_mm: dict
    rms_mm: dict                  # axle -> RMS of (model - log) over every sample
    mean_mm: dict                 # axle -> mean of (model - log)
    used: int                     # samples compared


def compare(speed_kph: np.ndarray, model: dict, logged: dict, source: str = "the log") -> Comparison:
    """``model`` and ``logged``: axle -> ride height [mm] at the same samples (nan: not compared)."""
    axles = [a for a in ("frh", "rrh") if logged.get(a) is not None]
    ok = np.isfinite(speed_kph)
    for a in axles:
        ok &= np.isfinite(model[a]) & np.isfinite(logged[a])
    if ok.sum() == 0:
        raise InputError(f"{source}: no logged sample with ride heights falls where the model has them "
                         "(within the solve's speeds, or the run's time)")
    v = speed_kph[ok]
    lo = np.floor(v.min() / BIN_KPH) * BIN_KPH
    edges = np.arange(lo, max(v.max(), lo) + BIN_KPH, BIN_KPH)
    if edges.size < 2:  # every sample at one speed, on a bin's edge
        edges = np.array([lo, lo + BIN_KPH])
    idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, edges.size - 2)
    n = np.bincount(idx, minlength=edges.size - 1)
    keep = n > 0

    def per_bin(x):
        return (np.bincount(idx, weights=x, minlength=edges.size - 1)[keep] / n[keep])

    lo, mo, rms, mean = {}, {}, {}, {}
    for a in axles:
        d = model[a][ok] - logged[a][ok]
        lo[a], mo[a] = per_bin(logged[a][ok]), per_bin(model[a][ok])
        rms[a], mean[a] = float(np.sqrt(np.mean(d ** 2))), float(np.mean(d))
    return Comparison(0.5 * (edges[:-1] + edges[1:])[keep], n[keep], lo, mo, rms, mean, int(ok.sum()))
