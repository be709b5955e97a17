"""Porpoising verdicts from time histories, and the driver's exposure (SPEC section 5).

Detection: each signal has its slow trend removed (the quasi-static solution at the instantaneous
speed), then a causal band-pass (1 to 30 Hz) keeps the oscillation (causal, so that nothing is
flagged before its cause: a zero-phase filter rings ahead of a bump). Cycles run between
upward zero crossings (with a small hysteresis) of the reference signal, the ride height that
moves most. A cycle porpoises when the peak-to-peak of either ride height exceeds its threshold
and either the pitch peak-to-peak or the vertical acceleration amplitude exceeds its own (for the
quarter car, ride height and acceleration); porpoising is at least ``cycles`` such cycles in a
row, and its onset is the start of the first of them.

Driver: vertical acceleration weighted by ISO 2631-1 Wk (band limiting high-pass 0.4 Hz,
acceleration-velocity transition 12.5 Hz, upward step 2.37/3.35 Hz; the 100 Hz low-pass is
kept when the sampling allows it), then weighted RMS, VDV = (int a_w^4 dt)^(1/4), and MTVV = the
largest 1 s running RMS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

G = 9.80665
BAND_HZ = (1.0, 30.0)

# ISO 2631-1 Wk parameters (Annex A): f1, f2, f3, f4, Q4, f5, Q5, f6, Q6
WK = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91)


def _wk_polynomials(include_lowpass: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (in s) of the Wk weighting: band-limiting high-pass (and low-pass),
    acceleration-velocity transition, upward step."""
    w = {k: 2 * np.pi * v for k, v in WK.items() if k.startswith("f")}
    q1 = 1 / np.sqrt(2)
    num = np.polymul([1, 0, 0], [1 / w["f3"], 1])
    den = np.polymul([1, w["f1"] / q1, w["f1"] ** 2], [1 / w["f4"] ** 2, 1 / (WK["q4"] * w["f4"]), 1])
    num = np.polymul(num, [1, w["f5"] / WK["q5"], w["f5"] ** 2])
    den = np.polymul(den, [1, w["f6"] / WK["q6"], w["f6"] ** 2])
    if include_lowpass:
        num = np.polymul(num, [w["f2"] ** 2])
        den = np.polymul(den, [1, w["f2"] / q1, w["f2"] ** 2])
    return num, den


def wk_analog(f_hz, include_lowpass: bool = True):
    """|Wk| of the analog weighting at frequencies ``f_hz``."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    num, den = _wk_polynomials(include_lowpass)
    return np.abs(np.polyval(num, s) / np.polyval(den, s))


def wk_filter(fs_hz: float):
    """Second-order sections of the Wk weighting for sampling rate ``fs_hz`` (bilinear transform);
    the 100 Hz low-pass is kept only when the sampling rate leaves room for it."""
    from scipy import signal  # lazy: keeps `solve` and `check` quick to start

    num, den = _wk_polynomials(WK["f2"] < 0.45 * fs_hz)
    z, p, k = signal.tf2zpk(num, den)
    zd, pd, kd = signal.bilinear_zpk(z, p, k, fs_hz)
    return signal.zpk2sos(zd, pd, kd)


@dataclass
class DriverMetrics:
    wk_rms_m_s2: float
    vdv_m_s175: float
    mtvv_m_s2: float


def driver_metrics(accel_m_s2: np.ndarray, fs_hz: float) -> DriverMetrics:
    from scipy import signal

    aw = signal.sosfilt(wk_filter(fs_hz), accel_m_s2)
    dt = 1 / fs_hz
    rms = float(np.sqrt(np.mean(aw ** 2)))
    vdv = float((np.sum(aw ** 4) * dt) ** 0.25)
    n = max(1, int(round(fs_hz)))
    run = np.sqrt(np.convolve(aw ** 2, np.ones(n) / n, mode="valid")) if aw.size >= n else np.array([rms])
    return DriverMetrics(rms, vdv, float(run.max()))


@dataclass
class Thresholds:
    rh_pp_mm: float = 2.0
    pitch_pp_deg: float = 0.1
    accel_g: float = 0.2
    cycles: int = 3


@dataclass
class Verdict:
    """Time-domain verdict of one run."""

    porpoising: bool
    onset_kph: float
    onset_s: float
    freq_hz: float
    frh_pp_mm: float
    rrh_pp_mm: float
    pitch_pp_deg: float
    peak_g: float
    plank_strikes: int
    tyre_liftoffs: int
    wk_rms_m_s2: float
    vdv_m_s175: float
    mtvv_m_s2: float
    cycles: int
    sustained: bool = False   # still over the thresholds in the last cycles of the run


def _band(x: np.ndarray, fs: float) -> np.ndarray:
    from scipy import signal

    sos = signal.butter(2, [BAND_HZ[0], min(BAND_HZ[1], 0.45 * fs)], btype="band", fs=fs, output="sos")
    # causal on purpose: a zero-phase filter would smear a bump's response to before the bump
    return signal.sosfilt(sos, x)


def _upward_crossings(x: np.ndarray, eps: float) -> list[int]:
    """Indices where ``x`` crosses zero upwards after having been below ``-eps`` (hysteresis)."""
    cross = np.flatnonzero((x[1:] >= 0) & (x[:-1] < 0)) + 1
    below = np.flatnonzero(x < -eps)
    out = []
    last = 0
    for i in cross:  # one pass over the crossings (tens to hundreds), not the samples
        j = np.searchsorted(below, last)
        if j < below.size and below[j] < i:
            out.append(int(i))
            last = i
    return out


def _events(flag: np.ndarray) -> int:
    return int(np.count_nonzero(flag[1:] & ~flag[:-1]) + (1 if flag.size and flag[0] else 0))


def detect(t_s, speed_kph, frh_mm, rrh_mm, pitch_deg, accel_g, trend, plank_n, tyre_f_n, tyre_r_n,
           thr: Thresholds, quarter: bool = False, seat_accel_g=None) -> Verdict:
    """Verdict of one run; ``trend`` holds the quasi-static frh, rrh, pitch at each sample.

    ``accel_g`` is the body's vertical acceleration at its CG (detection, peak g); the driver
    metrics use ``seat_accel_g`` (the driver's seat) when given.
    """
    fs = 1.0 / float(np.median(np.diff(t_s)))
    f = _band(frh_mm - trend[0], fs)
    r = _band(rrh_mm - trend[1], fs)
    p = _band(pitch_deg - trend[2], fs) if not quarter else np.zeros_like(f)
    a = _band(accel_g, fs)
    ref = r if np.std(r) >= np.std(f) else f
    eps = 0.05 * thr.rh_pp_mm / 2
    ups = _upward_crossings(ref, eps)
    starts = np.array(ups[:-1], dtype=int)
    ends = np.array(ups[1:], dtype=int)
    flags = []
    pp = []
    for s0, s1 in zip(starts, ends):
        seg = slice(s0, s1)
        rh_pp = max(np.ptp(f[seg]), np.ptp(r[seg]))
        pi_pp = np.ptp(p[seg])
        acc = np.max(np.abs(a[seg]))
        second = acc >= thr.accel_g if quarter else (pi_pp >= thr.pitch_pp_deg or acc >= thr.accel_g)
        # a "cycle" longer than the band's longest period is a quiet stretch, not an oscillation
        short = t_s[s1] - t_s[s0] <= 1.0 / BAND_HZ[0]
        flags.append(rh_pp >= thr.rh_pp_mm and second and short)
        pp.append((np.ptp(f[seg]), np.ptp(r[seg]), pi_pp))
    flags = np.array(flags, dtype=bool)
    onset_i = -1
    run = 0
    for k, fl in enumerate(flags):
        run = run + 1 if fl else 0
        if run >= thr.cycles:
            onset_i = k - thr.cycles + 1
            break
    metrics = driver_metrics((accel_g if seat_accel_g is None else seat_accel_g) * G, fs)
    common = dict(peak_g=float(np.max(np.abs(accel_g))), plank_strikes=_events(plank_n > 0),
                  tyre_liftoffs=_events((tyre_f_n <= 0) | (tyre_r_n <= 0)), wk_rms_m_s2=metrics.wk_rms_m_s2,
                  vdv_m_s175=metrics.vdv_m_s175, mtvv_m_s2=metrics.mtvv_m_s2)
    if onset_i < 0:
        allpp = np.array(pp) if pp else np.zeros((1, 3))
        return Verdict(False, np.nan, np.nan, np.nan, float(allpp[:, 0].max()), float(allpp[:, 1].max()),
                       float(allpp[:, 2].max()), cycles=0, **common)
    i0 = starts[onset_i]
    sel = np.flatnonzero(flags[onset_i:]) + onset_i
    durations = (t_s[ends[sel]] - t_s[starts[sel]])
    after = np.array(pp)[onset_i:]
    return Verdict(True, float(speed_kph[i0]), float(t_s[i0]), float(1.0 / np.median(durations)),
                   float(after[:, 0].max()), float(after[:, 1].max()), float(after[:, 2].max()),
                   cycles=int(flags[onset_i:].sum()), sustained=bool(flags[-thr.cycles:].all()), **common)
