"""Porpoising verdicts from time histories, and the driver's exposure.

Detection: each signal has its slow trend removed (the quasi-static solution at the instantaneous
speed), then a causal band-pass (1 to 30 Hz) keeps the oscillation (causal, so that nothing is
flagged before its cause: a zero-phase filter rings ahead of a bump). Cycles run between
upward zero crossings (with a small hysteresis) of the reference signal, the ride height that
moves most. A cycle is over the thresholds when the peak-to-peak of either ride height exceeds
its threshold and either the pitch peak-to-peak or the vertical acceleration amplitude exceeds its
own (for the quarter car, ride height and acceleration).

Porpoising is a self-sustained or growing oscillation, judged from its envelope: the ride-height
peak-to-peak of successive cycles. Over every window of ``cycles`` cycles over the thresholds in
a row (one cycle under them may interrupt a run: two modes beating), the least-squares slope of
the logarithm of the envelope per cycle is its growth; an oscillation whose envelope shrinks by
less than ``decay_pct_per_cycle`` per cycle, and whose last cycle in the window is within that
decay of the window's largest, is sustained (porpoising); one that shrinks faster is a bump
response (reported with its peak, the cycles over the thresholds and the time it took to decay),
never porpoising. A window is judged with its whole episode (its run of cycles over the thresholds):
an episode over before the end of the run while the speed held (constant or rising) died out on its
own, a bump response however a few of its cycles rose (two damped modes struck together beat: the
envelope rises for a cycle or two, then falls); one that ended because the car slowed below its
onset (a lap's braking) porpoises if its envelope did not decay while the speed held. The onset is
the first sustained window of a porpoising episode, dated at the first sample in
it where a ride height leaves the trend by half its peak-to-peak threshold: never before the
disturbance that starts it.

Driver: vertical acceleration weighted by ISO 2631-1 Wk (band limiting high-pass 0.4 Hz,
acceleration-velocity transition 12.5 Hz, upward step 2.37/3.35 Hz; the 100 Hz low-pass is
kept when the sampling allows it), then weighted RMS, VDV = (int a_w^4 dt)^(1/4), and MTVV = the
largest 1 s running RMS.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from numba import njit

G = 9.80665
BAND_HZ = (1.0, 30.0)
PARALLEL_MIN_RUNS = 64  # batches of at least twice this filter on two threads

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


@lru_cache(maxsize=16)
def wk_filter(fs_hz: float):
    """Second-order sections of the Wk weighting for sampling rate ``fs_hz`` (bilinear transform);
    the 100 Hz low-pass is kept only when the sampling rate leaves room for it."""
    def design():
        from scipy import signal  # lazy, and only once per installed source (see _designed)

        num, den = _wk_polynomials(WK["f2"] < 0.45 * fs_hz)
        z, p, k = signal.tf2zpk(num, den)
        zd, pd, kd = signal.bilinear_zpk(z, p, k, fs_hz)
        return signal.zpk2sos(zd, pd, kd)

    return _designed(f"wk {fs_hz!r} {sorted(WK.items())}", design)


def _designed(key: str, design) -> np.ndarray:
    """A filter design (second-order sections) by scipy, kept with the compiled kernels: importing
    scipy.signal costs about 0.5 s, more than the rest of a command's detection."""
    from ridecalc import kernel_cache

    return np.asarray(kernel_cache.remembered(key, lambda: design().tolist()), dtype=np.float64)


SOS_ROWS = 8  # rows filtered side by side: independent recurrences overlap in the processor


@njit(cache=True, nogil=True, error_model="numpy")
def _sosfilt_rows(sos, x, out):
    """Each row of ``x`` through the cascade ``sos`` from rest: scipy.signal.sosfilt's transposed
    direct form II with its operations in its order (the same bits; tested). SOS_ROWS rows advance
    together, sample by sample: one row's recurrence waits on its previous sample, so a row alone
    runs at the latency of its chain, several at once at the processor's throughput. Without the
    GIL, so that detect_batch's two threads filter at once."""
    ns = sos.shape[0]
    nr = x.shape[0]
    z0 = np.empty((ns, SOS_ROWS))
    z1 = np.empty((ns, SOS_ROWS))
    xc = np.empty(SOS_ROWS)
    for i0 in range(0, nr, SOS_ROWS):
        m = min(SOS_ROWS, nr - i0)
        z0[:] = 0.0
        z1[:] = 0.0
        for n in range(x.shape[1]):
            for k in range(m):
                xc[k] = x[i0 + k, n]
            for s in range(ns):
                b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
                for k in range(m):
                    xk = xc[k]
                    xn = b0 * xk + z0[s, k]
                    z0[s, k] = b1 * xk - a1 * xn + z1[s, k]
                    z1[s, k] = b2 * xk - a2 * xn
                    xc[k] = xn
            for k in range(m):
                out[i0 + k, n] = xc[k]


def sosfilt(sos: np.ndarray, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``scipy.signal.sosfilt(sos, x, axis=-1)`` from rest for 1-d or 2-d float ``x`` (rows),
    without importing scipy.signal; into ``out`` (C-contiguous, the shape of ``x``) if given."""
    a = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=np.float64)))
    sos = np.ascontiguousarray(sos, dtype=np.float64)
    if not np.all(sos[:, 3] == 1.0):
        raise ValueError("second-order sections must have a0 = 1")
    res = np.empty_like(a) if out is None else out.reshape(a.shape)
    _sosfilt_rows(sos, a, res)
    return res.reshape(np.shape(x))


@dataclass
class DriverMetrics:
    wk_rms_m_s2: float
    vdv_m_s1_75: float
    mtvv_m_s2: float


def driver_metrics(accel_m_s2: np.ndarray, fs_hz: float) -> DriverMetrics:
    """Metrics of one signal (see :func:`driver_metrics_batch`)."""
    rms, vdv, mtvv = driver_metrics_batch(np.asarray(accel_m_s2)[None, :], fs_hz)
    return DriverMetrics(float(rms[0]), float(vdv[0]), float(mtvv[0]))


def driver_metrics_batch(accel_m_s2: np.ndarray, fs_hz: float):
    """Wk-weighted RMS, VDV and MTVV of each row of ``accel_m_s2`` (B, samples)."""
    aw = sosfilt(wk_filter(float(fs_hz)), accel_m_s2)
    dt = 1 / fs_hz
    a2 = np.square(aw, out=aw)  # in place: the batch's size once
    rms = np.sqrt(a2.mean(axis=-1))
    n = max(1, int(round(fs_hz)))
    if a2.shape[-1] >= n:
        mtvv = np.sqrt(_max_running_mean(np.ascontiguousarray(a2), n))
    else:
        mtvv = rms
    vdv = (np.sum(np.square(a2, out=a2), axis=-1) * dt) ** 0.25
    return rms, vdv, mtvv


@njit(cache=True, nogil=True, error_model="numpy")
def _max_running_mean(a2, n):
    """Per row, the largest mean of ``n`` consecutive values (not below 0), from the running sum
    (the cumulative sum's own order of additions, so numpy's bits)."""
    out = np.empty(a2.shape[0])
    c = np.empty(a2.shape[1] + 1)
    for i in range(a2.shape[0]):
        c[0] = 0.0
        for k in range(a2.shape[1]):
            c[k + 1] = c[k] + a2[i, k]
        best = -np.inf
        for k in range(a2.shape[1] + 1 - n):
            m = (c[k + n] - c[k]) / n
            if m < 0.0:
                m = 0.0
            if m > best:
                best = m
        out[i] = best
    return out


@dataclass(frozen=True)
class Thresholds:
    rh_pp_mm: float = 2.0
    pitch_pp_deg: float = 0.1
    accel_g: float = 0.2
    cycles: int = 3
    decay_pct_per_cycle: float = 5.0

    @classmethod
    def of(cls, cfg) -> "Thresholds":
        """From a setup's ``porpoising`` section (anything with these attributes)."""
        return cls(cfg.rh_pp_mm, cfg.pitch_pp_deg, cfg.accel_g, cfg.cycles, cfg.decay_pct_per_cycle)

    @property
    def decay_per_cycle(self) -> float:
        """The same as a logarithmic decrement (ln of one cycle's amplitude over the next's)."""
        return -np.log1p(-self.decay_pct_per_cycle / 100.0)


@dataclass(frozen=True)
class Verdict:
    """Time-domain verdict of one run (one setup on one road)."""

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
    vdv_m_s1_75: float
    mtvv_m_s2: float
    cycles: int
    sustained: bool = False       # still over the thresholds in the last cycles of the run
    growth_pct_per_cycle: float = np.nan   # envelope growth at the onset (or over the bump response)
    bump_response: bool = False   # over the thresholds, then decaying
    bump_peak_pp_mm: float = np.nan
    bump_cycles: int = 0
    decay_s: float = np.nan
    seeds: int = 1                # runs (road seeds) this verdict summarises
    seeds_porpoising: int = 0
    onset_median_kph: float = np.nan
    onset_max_kph: float = np.nan
    min_frh_mm: float = np.nan    # the lowest ride heights of the run (of the ensemble: of every road)
    min_rrh_mm: float = np.nan


def _events(flag: np.ndarray) -> np.ndarray:
    """Number of times each row of ``flag`` switches on."""
    starts = flag[:, 1:] & ~flag[:, :-1]
    return starts.sum(axis=1) + flag[:, 0]


@lru_cache(maxsize=16)
def _band_sos(fs: float):
    band = [BAND_HZ[0], min(BAND_HZ[1], 0.45 * fs)]

    def design():
        from scipy import signal

        return signal.butter(2, band, btype="band", fs=fs, output="sos")

    return _designed(f"band {fs!r} {band!r}", design)


def _band(x: np.ndarray, fs: float, out=None) -> np.ndarray:
    # causal on purpose: a zero-phase filter would smear a bump's response to before the bump
    return sosfilt(_band_sos(float(fs)), x, out)


@njit(cache=True, nogil=True, error_model="numpy")
def _upward_crossings(x, eps):
    """Indices where ``x`` crosses zero upwards after having been below ``-eps`` since the last
    such crossing (hysteresis; fewer than two crossings are returned as they are). One compiled
    pass over the samples."""
    n = x.shape[0]
    cross = np.empty(n, np.int64)
    nc = 0
    for i in range(1, n):
        if x[i] >= 0.0 and x[i - 1] < 0.0:
            cross[nc] = i
            nc += 1
    if nc < 2:
        return cross[:nc].copy()
    out = np.empty(nc, np.int64)
    no = 0
    below = False  # x below -eps somewhere since the last accepted crossing (from sample 0 at first)
    p = 0
    for c in range(nc):
        i = cross[c]
        while p < i:
            if x[p] < -eps:
                below = True
            p += 1
        if below:
            out[no] = i
            no += 1
            below = False
    return out[:no].copy()


@njit(cache=True, nogil=True, error_model="numpy")
def _cycle_extremes(f, r, p, a, ups):
    """Per cycle ``[ups[k], ups[k + 1])``: the peak-to-peaks of ``f``, ``r``, ``p`` and the largest
    ``a`` (np.maximum/np.minimum, so numpy's reductions to the bit, NaN included). One pass."""
    n = ups.shape[0] - 1
    out = np.empty((4, n))
    for k in range(n):
        i0 = ups[k]
        fh, fl, rh, rl, ph, pl, ah = f[i0], f[i0], r[i0], r[i0], p[i0], p[i0], a[i0]
        for i in range(i0 + 1, ups[k + 1]):
            fh = np.maximum(fh, f[i])
            fl = np.minimum(fl, f[i])
            rh = np.maximum(rh, r[i])
            rl = np.minimum(rl, r[i])
            ph = np.maximum(ph, p[i])
            pl = np.minimum(pl, p[i])
            ah = np.maximum(ah, a[i])
        out[0, k] = fh - fl
        out[1, k] = rh - rl
        out[2, k] = ph - pl
        out[3, k] = ah
    return out[0], out[1], out[2], out[3]


def _slopes(y: np.ndarray, w: int) -> np.ndarray:
    """Least-squares slope of every window of ``w`` consecutive values of ``y``."""
    k = np.arange(w) - (w - 1) / 2.0
    return np.convolve(y, k[::-1] / np.sum(k * k), mode="valid")


def _runs_with_gaps(flags: np.ndarray, gap: int = 1) -> list[np.ndarray]:
    """Runs of flagged cycles that one unflagged cycle at a time may interrupt (beating modes)."""
    idx = np.flatnonzero(flags)
    if idx.size == 0:
        return []
    cut = np.flatnonzero(np.diff(idx) > gap + 1) + 1
    return np.split(idx, cut)


def detect_batch(t_s, speed_kph, frh_mm, rrh_mm, pitch_deg, accel_g, trend, plank_n, tyre_f_n, tyre_r_n,
                 thr, quarter: bool = False, seat_accel_g=None) -> list[Verdict]:
    """Verdicts of a batch of runs sharing their time base; the signals are (B, samples), ``trend``
    (B, 3, samples) the quasi-static frh, rrh and pitch; ``thr`` one Thresholds or one per run;
    ``speed_kph`` (samples,) for all runs or (B, samples).

    ``accel_g`` is the body's vertical acceleration at its CG (detection, peak g); the driver
    metrics use ``seat_accel_g`` (the driver's seat) when given.
    """
    nb, ns = frh_mm.shape
    thrs = list(thr) if isinstance(thr, (list, tuple)) else [thr] * nb
    fs = 1.0 / float(np.median(np.diff(t_s)))
    f, r, p, a = (np.empty((nb, ns)) for _ in range(4))  # band-passed frh, rrh, pitch; |accel|
    rms, vdv, mtvv, peak = (np.empty(nb) for _ in range(4))
    strikes, lift = np.empty(nb, np.int64), np.empty(nb, np.int64)
    rear_ref = np.empty(nb, bool)  # the rear ride height moves most: it times the cycles

    def signals(sl):
        """The per-sample stage of rows ``sl`` (compiled filters and numpy reductions: no GIL)."""
        # each signal less its trend, then filtered, in its own rows (the filter reads a sample
        # before it writes it): no temporaries of the batch's size
        for x, k, y in ((frh_mm, 0, f), (rrh_mm, 1, r)) + (() if quarter else ((pitch_deg, 2, p),)):
            np.subtract(x[sl], trend[sl, k], out=y[sl])
            _band(y[sl], fs, y[sl])
        if quarter:
            p[sl] = 0.0
        np.abs(_band(accel_g[sl], fs, a[sl]), out=a[sl])
        seat = accel_g if seat_accel_g is None else seat_accel_g
        rms[sl], vdv[sl], mtvv[sl] = driver_metrics_batch(seat[sl] * G, fs)
        peak[sl] = np.abs(accel_g[sl]).max(axis=1)
        strikes[sl] = _events(plank_n[sl] > 0)
        lift[sl] = _events((tyre_f_n[sl] <= 0) | (tyre_r_n[sl] <= 0))
        rear_ref[sl] = np.std(r[sl], axis=1) >= np.std(f[sl], axis=1)

    if nb >= 2 * PARALLEL_MIN_RUNS:  # two halves on two threads
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(2) as pool:
            list(pool.map(signals, (slice(0, nb // 2), slice(nb // 2, nb))))
    else:
        signals(slice(0, nb))
    low = np.stack([frh_mm.min(axis=1), rrh_mm.min(axis=1)], axis=1)
    out = []
    for i in range(nb):
        common = dict(peak_g=float(peak[i]), plank_strikes=int(strikes[i]), tyre_liftoffs=int(lift[i]),
                      wk_rms_m_s2=float(rms[i]), vdv_m_s1_75=float(vdv[i]), mtvv_m_s2=float(mtvv[i]),
                      min_frh_mm=float(low[i, 0]), min_rrh_mm=float(low[i, 1]))
        spd = speed_kph[i] if np.ndim(speed_kph) == 2 else speed_kph
        out.append(_verdict(t_s, spd, f[i], r[i], p[i], a[i], thrs[i], quarter, common, bool(rear_ref[i])))
    return out


def _cycle_table(t_s, f, r, p, a, thr: Thresholds, quarter: bool, rear_ref: bool | None = None):
    """Cycles between upward crossings of the ride height that moves most (the rear if
    ``rear_ref``; None: found here): their bounds and peak-to-peaks, which are over the
    thresholds, and the log of the envelope; None if < 1 cycle."""
    if rear_ref is None:
        rear_ref = np.std(r) >= np.std(f)
    ref = r if rear_ref else f
    ups = _upward_crossings(ref, 0.05 * thr.rh_pp_mm / 2)
    if ups.size < 2:
        return None
    starts, ends = ups[:-1], ups[1:]
    seg_f, seg_r, seg_p, acc = _cycle_extremes(f, r, p, a, ups)
    rh_pp = np.maximum(seg_f, seg_r)
    second = acc >= thr.accel_g if quarter else (seg_p >= thr.pitch_pp_deg) | (acc >= thr.accel_g)
    # a "cycle" longer than the band's longest period is a quiet stretch, not an oscillation
    short = (t_s[ends] - t_s[starts]) <= 1.0 / BAND_HZ[0]
    flags = (rh_pp >= thr.rh_pp_mm) & second & short
    return starts, ends, seg_f, seg_r, seg_p, flags, np.log(np.maximum(rh_pp, 1e-9))


def _first_sustained(log_env: np.ndarray, w: int, thr: Thresholds):
    """First window of ``w`` cycles whose envelope is sustained (see the module), and its growth."""
    g = _slopes(log_env, w)
    # ... and the window ends near its own peak: the forced rise into a bump's response (small
    # cycle, big cycle, smaller ones) has a rising slope but falls away from its peak
    peak = np.lib.stride_tricks.sliding_window_view(log_env, w).max(axis=1)
    ends_high = log_env[w - 1:] >= peak - (w - 1) * thr.decay_per_cycle
    ok = np.flatnonzero((g >= -thr.decay_per_cycle) & ends_high)
    return (int(ok[0]), float(g[ok[0]])) if ok.size else (-1, np.nan)


SPEED_FALL_KPH = 5.0  # an episode that ends with the car this much slower than at its fastest ended by braking


def _porpoises(span, starts, ends, flags, log_env, speed_kph, w: int, thr: Thresholds) -> tuple[int, float]:
    """Whether the episode ``span`` (cycles over the thresholds, one gap allowed) is porpoising: the
    index in ``span`` of its first sustained window and that window's growth, or (-1, nan).

    An episode still going at the end of the run porpoises from its first sustained window. One
    that is over before the end while the speed held (constant or rising) died out on its own: a
    bump response, whatever a few cycles of it did (two damped modes beat: the envelope rises for a
    cycle or two, then falls). One that ended because the car slowed (a lap's braking zone)
    porpoises if its envelope at constant or rising speed did not decay, over the whole episode."""
    k, g = _first_sustained(log_env[span], w, thr)
    if k < 0 or span[-1] >= flags.size - w:  # none, or still going at the end of the run
        return k, g
    v = speed_kph[starts[span]]
    fastest = np.maximum.accumulate(v)
    if speed_kph[ends[span[-1]]] >= fastest[-1] - SPEED_FALL_KPH:
        return -1, np.nan  # over while the conditions held
    steady = span[v >= fastest - SPEED_FALL_KPH]  # the cycles before the braking
    if steady.size < w or np.polyfit(np.arange(steady.size), log_env[steady], 1)[0] < -thr.decay_per_cycle:
        return -1, np.nan
    return k, g


def episodes(t_s, f, r, p, a, thr: Thresholds, quarter: bool = False, speed_kph=None) -> list[tuple[int, int]]:
    """Sample ranges where the band-passed signals porpoise: from each sustained window to the end
    of its run of cycles over the thresholds (a lap can porpoise on every straight); ``speed_kph``
    at each sample (see :func:`_porpoises`; None: a constant speed)."""
    table = _cycle_table(t_s, f, r, p, a, thr, quarter)
    if table is None:
        return []
    starts, ends, _, _, _, flags, log_env = table
    speed = np.zeros(np.size(t_s)) if speed_kph is None else np.asarray(speed_kph, float)
    w = max(int(thr.cycles), 2)
    out = []
    for run in _runs_with_gaps(flags):
        span = np.arange(run[0], run[-1] + 1)
        if run.size >= w:
            k, _ = _porpoises(span, starts, ends, flags, log_env, speed, w, thr)
            if k >= 0:
                out.append((int(starts[span[k]]), int(ends[span[-1]])))
    return out


def _verdict(t_s, speed_kph, f, r, p, a, thr: Thresholds, quarter: bool, common: dict, rear_ref=None) -> Verdict:
    table = _cycle_table(t_s, f, r, p, a, thr, quarter, rear_ref)
    if table is None:
        return Verdict(False, np.nan, np.nan, np.nan, float(np.ptp(f)), float(np.ptp(r)), float(np.ptp(p)),
                       cycles=0, **common)
    starts, ends, seg_f, seg_r, seg_p, flags, log_env = table
    w = max(int(thr.cycles), 2)
    onset_k, growth = -1, np.nan
    bump = None
    for run in _runs_with_gaps(flags):
        span = np.arange(run[0], run[-1] + 1)
        if run.size < w:
            if bump is None:  # too short to sustain anything: a bump response of a cycle or two
                gr = float(np.polyfit(np.arange(span.size), log_env[span], 1)[0]) if span.size > 1 else np.nan
                bump = (span, gr)
            continue
        k, g = _porpoises(span, starts, ends, flags, log_env, speed_kph, w, thr)
        if k >= 0:
            onset_k, growth = int(span[k]), g
            break
        if bump is None:
            bump = (span, float(np.polyfit(np.arange(span.size), log_env[span], 1)[0]))
    bump_fields = {}
    if bump is not None:
        span, gr = bump
        # the peak includes the half cycle before the first upward crossing (a bump's first dip)
        i1 = ends[span[-1]]
        i0 = max(0, starts[span[0]] - int(np.median(ends[span] - starts[span])))
        peak = max(float(np.ptp(f[i0:i1])), float(np.ptp(r[i0:i1])))
        bump_fields = dict(bump_response=True, bump_peak_pp_mm=peak,
                           bump_cycles=int(flags[span].sum()), decay_s=float(t_s[ends[span[-1]]] - t_s[starts[span[0]]]),
                           growth_pct_per_cycle=100.0 * float(np.expm1(gr)))
    if onset_k < 0:
        return Verdict(False, np.nan, np.nan, np.nan, float(seg_f.max()), float(seg_r.max()), float(seg_p.max()),
                       cycles=0, **bump_fields, **common)
    s0, s1 = starts[onset_k], ends[min(onset_k + w - 1, ends.size - 1)]
    dev = np.maximum(np.abs(f[s0:s1]), np.abs(r[s0:s1]))
    i0 = s0 + int(np.argmax(dev >= thr.rh_pp_mm / 2)) if (dev >= thr.rh_pp_mm / 2).any() else s0
    sel = np.flatnonzero(flags[onset_k:]) + onset_k
    durations = t_s[ends[sel]] - t_s[starts[sel]]
    tail = flags[-w:]
    return Verdict(True, float(speed_kph[i0]), float(t_s[i0]), float(1.0 / np.median(durations)),
                   float(seg_f[onset_k:].max()), float(seg_r[onset_k:].max()), float(seg_p[onset_k:].max()),
                   cycles=int(sel.size), sustained=bool(tail.sum() >= tail.size - 1 and tail[-1]),
                   growth_pct_per_cycle=100.0 * float(np.expm1(growth)), **common)


def detect(t_s, speed_kph, frh_mm, rrh_mm, pitch_deg, accel_g, trend, plank_n, tyre_f_n, tyre_r_n,
           thr: Thresholds, quarter: bool = False, seat_accel_g=None) -> Verdict:
    """Verdict of one run (see :func:`detect_batch`); ``trend`` holds the quasi-static frh, rrh,
    pitch at each sample."""
    row = lambda x: None if x is None else np.asarray(x, float)[None, :]  # noqa: E731
    return detect_batch(t_s, speed_kph, row(frh_mm), row(rrh_mm), row(pitch_deg), row(accel_g),
                        np.asarray(trend, float)[None, :3], row(plank_n), row(tyre_f_n), row(tyre_r_n), thr,
                        quarter, row(seat_accel_g))[0]


def ensemble(verdicts: list[Verdict]) -> Verdict:
    """One verdict over runs of one setup on several roads: decided on the earliest onset (its run
    gives the other figures), with the median and the latest onset among the runs that porpoise."""
    hits = [v for v in verdicts if v.porpoising]
    low = dict(min_frh_mm=min(v.min_frh_mm for v in verdicts), min_rrh_mm=min(v.min_rrh_mm for v in verdicts))
    if not hits:
        pick = max(verdicts, key=lambda v: (v.bump_peak_pp_mm if v.bump_response else -1.0))
        return replace(pick, seeds=len(verdicts), **low)
    on = np.array([v.onset_kph for v in hits])
    first = hits[int(np.argmin(on))]
    return replace(first, seeds=len(verdicts), seeds_porpoising=len(hits), onset_median_kph=float(np.median(on)),
                   onset_max_kph=float(on.max()), **low)
