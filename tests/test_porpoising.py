"""Porpoising detection, the ISO 2631-1 Wk weighting, and the bundled cases in the time domain."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from reference_values import (
    SETUP2_FREQ_HZ,
    SETUP2_ONSET_KPH,
    SETUP3_DELAY_KPH,
    TD_RAMP_LAG_KPH,
    TD_VS_STABILITY_KPH,
)
from typer.testing import CliRunner

from ridecalc.analysis import porpoising, runs
from ridecalc.cli import app
from ridecalc.input.config import load_setup

# ISO 2631-1:1997 Table 3, Wk weighting factors (x1000) at one-third octave band centres
WK_TABLE = {0.5: 418, 0.63: 459, 0.8: 477, 1.0: 482, 1.25: 484, 1.6: 494, 2.0: 531, 2.5: 631, 3.15: 804,
            4.0: 967, 5.0: 1039, 6.3: 1054, 8.0: 1036, 10.0: 988, 12.5: 902, 16.0: 768, 20.0: 636, 25.0: 513,
            31.5: 405, 40.0: 314}


def test_wk_analog_matches_the_standard_table():
    f = np.array(list(WK_TABLE))
    np.testing.assert_allclose(porpoising.wk_analog(f), np.array(list(WK_TABLE.values())) / 1000, rtol=0.02)


def test_wk_digital_filter_at_the_output_rate():
    from scipy import signal

    fs = 200.0
    f = np.array([1.0, 2.0, 4.0, 6.3, 8.0, 12.5, 20.0])
    _, h = signal.sosfreqz(porpoising.wk_filter(fs), worN=f, fs=fs)
    np.testing.assert_allclose(np.abs(h), [WK_TABLE[x] / 1000 for x in f], rtol=0.03)


@pytest.mark.parametrize("fs", [50.0, 200.0, 1000.0])
def test_our_sosfilt_is_scipys_bit_for_bit(fs):
    """The compiled cascade replaces scipy.signal.sosfilt (whose import costs half a second):
    the same operations in the same order give the same bits, on rows (more than one block of
    rows filtered side by side, and a part-filled one) and on one signal."""
    from scipy import signal

    x = np.random.default_rng(int(fs)).standard_normal((porpoising.SOS_ROWS + 3, 2001)) * 10.0
    for sos in (porpoising._band_sos(fs), porpoising.wk_filter(fs)):
        np.testing.assert_array_equal(porpoising.sosfilt(sos, x), signal.sosfilt(sos, x, axis=-1))
        np.testing.assert_array_equal(porpoising.sosfilt(sos, x[0]), signal.sosfilt(sos, x[0]))


def test_compiled_crossings_and_running_mean_against_plain_definitions():
    """Upward zero crossings with hysteresis (accepted only after the signal went below -eps since
    the last accepted one) and the largest 1 s running mean, against sample-by-sample Python."""
    rng = np.random.default_rng(7)

    def crossings(x, eps):
        cross = [i for i in range(1, x.size) if x[i] >= 0 and x[i - 1] < 0]
        if len(cross) < 2:
            return cross
        out, last = [], 0
        for i in cross:
            if any(v < -eps for v in x[last:i]):
                out.append(i)
                last = i
        return out

    for _ in range(200):
        x = np.cumsum(rng.standard_normal(int(rng.integers(2, 400)))) * rng.uniform(0.01, 1.0)
        x -= x.mean()
        eps = float(rng.uniform(0.0, 1.0))
        assert porpoising._upward_crossings(x, eps).tolist() == crossings(x, eps)
    a2 = rng.standard_normal((3, 500)) ** 2
    n = 50
    plain = [max(max(sum(row[k:k + n].tolist()) / n for k in range(row.size - n + 1)), 0.0) for row in a2]
    np.testing.assert_allclose(porpoising._max_running_mean(a2, n), plain, rtol=1e-12)


def test_compiled_cycle_extremes_are_numpys_segment_reductions():
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(5, 300))
        f, r, p, a = (rng.standard_normal(n) for _ in range(4))
        if rng.random() < 0.2:
            r[int(rng.integers(n))] = np.nan  # NaN propagates as in np.maximum.reduceat
        ups = np.unique(rng.integers(0, n, int(rng.integers(2, 12))))
        if ups.size < 2:
            continue
        starts, end = ups[:-1], ups[-1]

        def pp(x):
            return np.maximum.reduceat(x[:end], starts) - np.minimum.reduceat(x[:end], starts)

        got = porpoising._cycle_extremes(f, r, p, a, ups)
        want = (pp(f), pp(r), pp(p), np.maximum.reduceat(a[:end], starts))
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)


def test_filter_designs_are_remembered_exactly(tmp_path, monkeypatch):
    """A design kept in the kernel folder reads back as the same float64 bits, and a damaged file
    is designed again rather than trusted."""
    from ridecalc import kernel_cache
    from scipy import signal

    monkeypatch.setattr(kernel_cache, "_FOLDER", [tmp_path])
    fresh = signal.butter(2, [1.0, 30.0], btype="band", fs=200.0, output="sos")
    calls = []

    def design():
        calls.append(1)
        return fresh.tolist()

    first = np.asarray(kernel_cache.remembered("band", design))
    again = np.asarray(kernel_cache.remembered("band", design))
    np.testing.assert_array_equal(first, fresh)
    np.testing.assert_array_equal(again, fresh)
    assert len(calls) == 1 and (tmp_path / "designs.json").is_file()
    (tmp_path / "designs.json").write_text("{not json")
    np.testing.assert_array_equal(np.asarray(kernel_cache.remembered("band", design)), fresh)
    assert len(calls) == 2


def test_driver_metrics_of_a_pure_sine():
    fs, f, a = 200.0, 6.3, 2.0
    t = np.arange(0, 20, 1 / fs)
    m = porpoising.driver_metrics(a * np.sin(2 * np.pi * f * t), fs)
    expected = a / np.sqrt(2) * WK_TABLE[6.3] / 1000
    assert m.wk_rms_m_s2 == pytest.approx(expected, rel=0.03)
    assert m.mtvv_m_s2 == pytest.approx(expected, rel=0.05)
    # VDV of a sine: (3/8 a_w^4 T)^(1/4)
    assert m.vdv_m_s1_75 == pytest.approx((3 / 8 * (a * WK_TABLE[6.3] / 1000) ** 4 * 20) ** 0.25, rel=0.05)


def _synthetic(onset_s, grow=True):
    fs = 200.0
    t = np.arange(0, 10, 1 / fs)
    amp = np.where(t < onset_s, 0.2, 0.2 + 3.0 * (t - onset_s)) if grow else np.full_like(t, 0.2)
    osc = amp * np.sin(2 * np.pi * 7.0 * t)
    speed = 150 + 10 * t
    trend = np.vstack([10 - 0.5 * t, 25 - 0.5 * t, np.zeros_like(t)])
    frh, rrh = trend[0] + 0.5 * osc, trend[1] + osc
    pitch = np.degrees(np.arctan((rrh - frh) / 3120.0))
    trend[2] = np.degrees(np.arctan((trend[1] - trend[0]) / 3120.0))
    accel = -(2 * np.pi * 7.0) ** 2 * osc * 1e-3 / 9.80665
    z = np.zeros_like(t)
    return t, speed, frh, rrh, pitch, accel, trend, z, z + 1000, z + 1000


def test_detection_finds_a_growing_oscillation_and_its_onset():
    v = porpoising.detect(*_synthetic(5.0), porpoising.Thresholds())
    assert v.porpoising
    # rrh pp reaches 2 mm when 2 * (0.2 + 3 (t - 5)) = 2, t = 5.27 s; then 3 cycles in a row
    assert 5.1 < v.onset_s < 5.6
    assert v.onset_kph == pytest.approx(150 + 10 * v.onset_s)
    assert v.freq_hz == pytest.approx(7.0, rel=0.05)
    assert v.sustained


def test_a_big_batch_on_two_threads_gives_each_run_its_own_verdict():
    """From 2 x PARALLEL_MIN_RUNS runs the per-sample stage runs on two threads, each on its
    half of the rows: every run's verdict is the one it gets alone (mixed runs, some porpoising)."""
    n = 2 * porpoising.PARALLEL_MIN_RUNS + 3
    rows = [_synthetic(3.0 + 0.05 * k, grow=k % 3 != 0) for k in range(n)]
    t, speed = rows[0][0], rows[0][1]
    stack = [np.stack([r[j] for r in rows]) for j in range(2, 10)]
    seat = stack[3] * 1.1
    batch = porpoising.detect_batch(t, speed, *stack, porpoising.Thresholds(), seat_accel_g=seat)
    alone = [porpoising.detect(*r, porpoising.Thresholds(), seat_accel_g=seat[k]) for k, r in enumerate(rows)]
    assert n // 2 < sum(v.porpoising for v in batch) < n
    for b, a in zip(batch, alone):
        assert repr(b) == repr(a)  # every field, NaN in the same places


def test_small_steady_oscillation_is_not_porpoising():
    v = porpoising.detect(*_synthetic(5.0, grow=False), porpoising.Thresholds())
    assert not v.porpoising and v.rrh_pp_mm == pytest.approx(0.4, rel=0.1)


def _signals(amp, fs=200.0, f_hz=7.0, duration_s=10.0):
    """Ride heights oscillating at ``f_hz`` with the envelope ``amp(t)`` [mm pp of the rear],
    starting downwards (over a bump the ride height dips first)."""
    t = np.arange(0, duration_s, 1 / fs)
    a = amp(t)
    osc = -0.5 * a * np.sin(2 * np.pi * f_hz * t)
    trend = np.vstack([np.full_like(t, 10.0), np.full_like(t, 25.0), np.zeros_like(t)])
    frh, rrh = trend[0] + 0.5 * osc, trend[1] + osc
    pitch = np.degrees(np.arctan((rrh - frh) / 3120.0))
    accel = -(2 * np.pi * f_hz) ** 2 * osc * 1e-3 / 9.80665
    z = np.zeros_like(t)
    return t, 150 + 10 * t, frh, rrh, pitch, accel, trend, z, z + 1000, z + 1000


@pytest.mark.parametrize("zeta", [0.02, 0.05, 0.15])
def test_a_decaying_response_is_a_bump_response_not_porpoising(zeta):
    """A lightly damped mode struck at t = 3 s: 10 mm peak-to-peak, then the envelope of a linear
    oscillator, exp(-zeta w t). Over the thresholds for several cycles, but it decays."""
    w = 2 * np.pi * 7.0
    sig = _signals(lambda t: np.where(t >= 3.0, 10.0 * np.exp(-zeta * w * (t - 3.0)), 0.0))
    v = porpoising.detect(*sig, porpoising.Thresholds())
    assert not v.porpoising and v.bump_response
    # the largest cycle of the rear ride height itself (one period = 200 / 7 samples)
    rrh = sig[3] - sig[6][1]
    first = np.ptp(rrh[600:600 + 29])
    assert v.bump_peak_pp_mm == pytest.approx(first, rel=0.15)
    # the envelope shrinks by the logarithmic decrement each cycle
    per_cycle = np.exp(-2 * np.pi * zeta / np.sqrt(1 - zeta ** 2)) - 1
    if v.bump_cycles > 2:
        assert v.growth_pct_per_cycle == pytest.approx(100 * per_cycle, abs=4.0)
    # over the 2 mm threshold until the peak-to-peak has decayed to 2 mm: that many cycles, that long
    t_over = np.log(first / 2.0) / (zeta * w)
    assert v.decay_s == pytest.approx(t_over, abs=1.5 / 7.0)
    assert abs(v.bump_cycles - t_over * 7.0) <= 1.5


def test_a_steady_oscillation_over_the_thresholds_is_porpoising():
    """A limit cycle (constant 6 mm peak-to-peak from t = 4 s) does not decay: porpoising, dated at
    its start, never before it."""
    v = porpoising.detect(*_signals(lambda t: np.where(t >= 4.0, 6.0, 0.05)), porpoising.Thresholds())
    assert v.porpoising and v.sustained and not v.bump_response
    assert 4.0 <= v.onset_s < 4.0 + 2 / 7.0   # within the first cycles (the band-pass rings in)
    assert abs(v.growth_pct_per_cycle) < 3.0   # flat, but for the band-pass ringing in


def test_slow_decay_below_the_threshold_rate_counts_as_sustained():
    """The line between the two is ``decay_pct_per_cycle``: 3 % a cycle is sustained at the
    default 5 %, a bump response at 2 %."""
    amp = lambda t: np.where(t >= 2.0, 12.0 * 0.97 ** ((t - 2.0) * 7.0), 0.0)  # noqa: E731
    assert porpoising.detect(*_signals(amp), porpoising.Thresholds()).porpoising
    v = porpoising.detect(*_signals(amp), porpoising.Thresholds(decay_pct_per_cycle=2.0))
    assert not v.porpoising and v.bump_response


def _two_modes(f1, f2, z1, z2, ratio, phase, speed=None, fs=200.0, duration_s=8.0, struck_s=1.0, pp_mm=8.0):
    """Heave and pitch modes struck together at ``struck_s``: each a damped sine (``ratio`` the pitch
    mode's amplitude over the heave's), FRH = heave - pitch, RRH = heave + pitch, so the ride heights
    beat at f2 - f1 while each mode decays."""
    t = np.arange(0, duration_s, 1 / fs)
    tau = np.clip(t - struck_s, 0.0, None)
    on = t >= struck_s
    heave = on * np.exp(-z1 * 2 * np.pi * f1 * tau) * np.sin(2 * np.pi * f1 * tau)
    pitch = on * ratio * np.exp(-z2 * 2 * np.pi * f2 * tau) * np.sin(2 * np.pi * f2 * tau + phase)
    scale = pp_mm / 2 / max(np.abs(heave + pitch).max(), np.abs(heave - pitch).max())
    trend = np.vstack([np.full_like(t, 10.0), np.full_like(t, 25.0), np.zeros_like(t)])
    frh, rrh = trend[0] + scale * (heave - pitch), trend[1] + scale * (heave + pitch)
    trend[2] = np.degrees(np.arctan((trend[1] - trend[0]) / 3120.0))
    pitch_deg = np.degrees(np.arctan((rrh - frh) / 3120.0))
    accel = np.gradient(np.gradient((frh + rrh) / 2 * 1e-3, t), t) / 9.80665
    z = np.zeros_like(t)
    return t, np.full_like(t, 240.0) if speed is None else speed(t), frh, rrh, pitch_deg, accel, trend, z, z + 1000, z + 1000


@pytest.mark.parametrize("f1, f2", [(6.3, 7.9), (6.0, 8.0), (7.0, 7.6)])
@pytest.mark.parametrize("z1, z2", [(0.01, 0.02), (0.025, 0.025), (0.05, 0.03)])
@pytest.mark.parametrize("ratio, phase", [(1.0, 0.0), (0.6, 1.3), (1.5, 2.8)])
def test_two_damped_modes_beating_are_a_bump_response(f1, f2, z1, z2, ratio, phase):
    v = porpoising.detect(*_two_modes(f1, f2, z1, z2, ratio, phase), porpoising.Thresholds())
    assert not v.porpoising, (v.growth_pct_per_cycle, v.cycles)
    assert v.bump_response


def test_porpoising_that_ends_because_the_car_brakes_stays_porpoising():
    """Growing at rising speed, then the car brakes below its onset and it dies away before the
    run's end: porpoising. The same envelope at constant speed is a response that died on its own."""
    def amp(t):
        grow = np.where(t < 2.0, 0.0, 4.0 * 1.03 ** ((t - 2.0) * 7.0))  # +3 % a cycle from 2 s
        return np.where(t < 5.0, grow, grow * np.exp(-(t - 5.0) * 3.0))  # then gone within 1.5 s

    braking = lambda t: np.where(t < 5.0, 200 + 10 * t, 250 - 40 * (t - 5.0))  # noqa: E731
    sig = list(_signals(amp, duration_s=8.0))
    sig[1] = braking(sig[0])
    v = porpoising.detect(*sig, porpoising.Thresholds())
    assert v.porpoising and not v.sustained and 220 <= v.onset_kph <= 235
    sig[1] = np.full_like(sig[0], 240.0)
    v = porpoising.detect(*sig, porpoising.Thresholds())
    assert not v.porpoising and v.bump_response


def test_single_bumps_on_a_linearly_stable_half_car_are_bump_responses():
    """#4 (+10/+20 mm) is linearly stable to its top speed, lightly damped near it (least damping
    ratio 0.03 at 240 kph, 0.018 at 280; heave 6.3 Hz, pitch 8.2 Hz at 240): single bumps of 2 to 15 mm at
    constant speed on 10 roads are bump responses, never porpoising."""
    from ridecalc.input.config import Bump, Manoeuvre

    base = load_setup(CONFIGS / "setup4_raised_10_20.yaml")
    assert runs.stability_of([base], [200.0, 240.0, 280.0])[0].stable.all()
    responses = 0
    for kph in (200.0, 240.0, 280.0):
        for mm in (2.0, 5.0, 10.0, 15.0):
            road = base.road.model_copy(update={"bumps": [Bump(height_mm=mm, length_m=1.0, at_s=1.0)],
                                                "roughness": base.road.roughness.model_copy(update={"seeds": 10})})
            s = base.model_copy(update={"manoeuvre": Manoeuvre(type="constant", speed_kph=kph, duration_s=4.0),
                                        "road": road})
            out = runs.simulate([s])
            assert len(out.runs) == 10
            assert not any(r.porpoising for r in out.runs), (kph, mm)
            responses += sum(r.bump_response for r in out.runs)
    assert responses >= 60  # most runs rise over the thresholds: the rule was exercised


@pytest.fixture(scope="module")
def verdicts():
    names = ["setup1_baseline", "setup2_porpoising", "setup3_raised_5_10", "setup4_raised_10_20",
             "setup2_damping_x2"]
    out = {}
    for n in names:
        s = load_setup(CONFIGS / f"{n}.yaml")
        out[n] = runs.simulate([s])
    return out


def test_setup1_does_not_porpoise_on_the_default_road(verdicts):
    assert not verdicts["setup1_baseline"].verdicts[0].porpoising


def test_setup2_porpoises_after_its_stability_onset(verdicts):
    """The stability onset lies in the spec's range; on the 7.5 kph/s ramp the time domain sees the
    oscillation later, once it has grown from the road's level to the thresholds (README)."""
    v = verdicts["setup2_porpoising"].verdicts[0]
    st, _ = runs.stability_of([load_setup(CONFIGS / "setup2_porpoising.yaml")], np.arange(150, 291, 5.0))
    assert SETUP2_ONSET_KPH[0] <= st.onset_kph[0] <= SETUP2_ONSET_KPH[1]
    assert v.porpoising and v.seeds == 5 and v.seeds_porpoising == 5
    assert st.onset_kph[0] < v.onset_kph <= v.onset_median_kph <= v.onset_max_kph
    assert v.onset_median_kph - st.onset_kph[0] <= TD_RAMP_LAG_KPH
    assert v.onset_max_kph - v.onset_kph <= 10.0      # the seed ensemble's spread
    assert SETUP2_FREQ_HZ[0] <= v.freq_hz <= SETUP2_FREQ_HZ[1]
    assert v.pitch_pp_deg > 0.1


def test_a_slower_ramp_brings_the_time_domain_onset_to_the_stability_onset(tmp_path):
    """The lag is the ramp's: over 160 s instead of 20 s the oscillation has time to grow, and the
    ensemble's median onset comes within TD_VS_STABILITY_KPH of the linear one."""
    text = (CONFIGS / "setup2_porpoising.yaml").read_text().replace("duration_s: 20}", "duration_s: 160}")
    path = tmp_path / "slow.yaml"
    path.write_text(text.replace("car: gp2_car.yaml", f"car: {CONFIGS / 'gp2_car.yaml'}"))
    s = load_setup(path)
    v = runs.simulate([s]).verdicts[0]
    st, _ = runs.stability_of([s], np.arange(150, 291, 5.0))
    assert v.porpoising and abs(v.onset_median_kph - st.onset_kph[0]) <= TD_VS_STABILITY_KPH


def test_the_road_does_not_depend_on_the_run_length():
    """Same seed, same road under the car at the same distance: --duration 20, 25 and 50 on #2's
    20 s ramp give one onset (the ramp holds 300 kph after 20 s)."""
    s = load_setup(CONFIGS / "setup2_porpoising.yaml")
    on = {d: runs.simulate([s], duration_s=d, seeds=2).verdicts[0] for d in (20.0, 25.0, 50.0)}
    assert len({(v.onset_kph, v.onset_s, v.onset_median_kph) for v in on.values()}) == 1


def test_setup2_has_less_average_downforce_than_setup1(verdicts):
    o1, o2 = verdicts["setup1_baseline"], verdicts["setup2_porpoising"]
    fz = lambda o: (o.sim["aero_f"][0] + o.sim["aero_r"][0]).mean()  # noqa: E731
    assert fz(o2) < fz(o1)


def test_raised_setups_and_damping(verdicts):
    v2 = verdicts["setup2_porpoising"].verdicts[0]
    for n in ("setup3_raised_5_10", "setup4_raised_10_20"):
        v = verdicts[n].verdicts[0]
        assert not v.porpoising or v.onset_kph >= v2.onset_kph + SETUP3_DELAY_KPH


QUARTER = ["quarter_static_floor", "quarter_dynamic", "quarter_damping_up", "quarter_damping_far_up",
           "quarter_damping_up_bump"]


@pytest.fixture(scope="module")
def quarter():
    return {n: runs.simulate([load_setup(CONFIGS / f"{n}.yaml")]) for n in QUARTER}


def test_quarter_car_cases_of_the_article(quarter):
    v = {n: quarter[n].verdicts[0] for n in QUARTER}
    assert not v["quarter_static_floor"].porpoising            # static map alone: no porpoising
    assert v["quarter_dynamic"].porpoising and v["quarter_dynamic"].sustained
    assert not v["quarter_damping_up"].porpoising              # more damping removes it
    assert v["quarter_damping_far_up"].porpoising              # far more brings it back
    # the bump at 10 s sets off a large oscillation that dies out: a bump response, not porpoising
    bump = v["quarter_damping_up_bump"]
    assert not bump.porpoising and bump.bump_response
    assert bump.bump_peak_pp_mm > 10.0 and bump.growth_pct_per_cycle < -10.0 and bump.decay_s < 2.0


def test_a_kerb_sets_off_porpoising_on_a_linearly_stable_car(tmp_path):
    """The article's kerb: on the stalling floor at 182 kph the car is linearly stable and stays
    quiet without a kerb, a 10 mm kerb dies out, and the bundled 20 mm kerb starts a limit cycle
    that is still going 10 s later (dated after the kerb, never before)."""
    path = CONFIGS / "quarter_stall_kerb.yaml"
    s = load_setup(path)
    st, _ = runs.stability_of([s], [182.0])
    assert np.nanmin(st.zeta[0, 0]) > 0.02                      # linearly stable, clearly
    v = runs.simulate([s]).verdicts[0]
    assert v.porpoising and v.sustained and v.onset_s >= 2.0
    o = runs.simulate([s])
    late = o.sim.t_s > 8.0
    assert np.ptp(o.sim["frh"][0][late]) > 20e-3                 # 10 s after the kerb: > 20 mm pp
    for h, porpoises in ((0.0, False), (10.0, False)):
        text = path.read_text().replace("height_mm: 20.0", f"height_mm: {h}")
        other = tmp_path / f"kerb{h:g}.yaml"
        other.write_text(text.replace("../aero_maps/", f"{CONFIGS.parent / 'aero_maps'}/"))
        w = runs.simulate([load_setup(other)]).verdicts[0]
        assert w.porpoising == porpoises and (h == 0.0 or w.bump_response)


def test_kerb_thresholds_fall_towards_the_linear_onset():
    """The smallest kerb that sets it off shrinks as the speed nears the linear onset (188 kph), and
    it is the smallest: the next height down, run alone, decays."""
    s = load_setup(CONFIGS / "quarter_stall_kerb.yaml")
    sp = np.array([165.0, 180.0, 185.0])
    k = runs.kerb_thresholds(s, sp)
    assert np.isnan(k[0]) and k[1] > k[2] > 0                   # 165: not even 40 mm; then 20, 15
    heights = np.array(runs.KERB_HEIGHTS_MM)
    below = heights[heights < k[2]].max()
    assert np.isnan(runs.kerb_thresholds(s, [185.0], heights_mm=(below,))[0])


def test_stability_cli_kerb_column():
    r = CliRunner().invoke(app, ["stability", str(CONFIGS / "quarter_stall_kerb.yaml"), "--kerb",
                                 "--speeds", "180:190:5", "-f", "json"])
    assert r.exit_code == 0, r.output
    import json

    rows = {row["speed_kph"]: row["kerb_trigger_mm"] for row in json.loads(r.stdout)["rows"]}
    # 185 kph: a 12 mm kerb's response decays (7.8 mm peak-to-peak to 0.8 mm over 20 cycles at constant
    # speed: a bump response, not porpoising, since 0.7); 15 mm grows into a limit cycle of 32 mm
    assert rows[180] == 20 and rows[185] == 15 and rows[190] == 0


def test_far_more_damping_bounces_on_the_tyres(quarter):
    o = quarter["quarter_damping_far_up"]
    late = o.sim.t_s > o.verdicts[0].onset_s
    susp = np.ptp(o.sim["w_f"][0][late])
    tyre = np.ptp(o.sim["dr_f"][0][late])
    assert tyre > 2 * susp
    o = quarter["quarter_dynamic"]
    late = o.sim.t_s > o.verdicts[0].onset_s
    assert np.ptp(o.sim["w_f"][0][late]) > np.ptp(o.sim["dr_f"][0][late])


def test_simulate_cli_trace_and_fail_on_porpoising(tmp_path):
    runner = CliRunner()
    out = tmp_path / "trace.csv"
    r = runner.invoke(app, ["simulate", str(CONFIGS / "setup2_porpoising.yaml"), "-o", str(out),
                            "--fail-on-porpoising"])
    assert r.exit_code == 1
    assert "PORPOISING from" in r.stdout
    head = out.read_text().splitlines()
    for col in ("time_s", "speed_kph", "frh_mm", "rrh_mm", "pitch_deg", "downforce_front_n", "downforce_rear_n",
                "accel_vertical_g"):
        assert col in head[0].split(",")
    assert len(head) == 4002
    r = runner.invoke(app, ["simulate", str(CONFIGS / "setup1_baseline.yaml"), "--fail-on-porpoising", "-f", "json"])
    assert r.exit_code == 0 and '"porpoising": false' in r.stdout


def test_a_verdict_gives_the_lowest_ride_heights_of_its_roads():
    s = load_setup(CONFIGS / "setup1_baseline.yaml")
    out = runs.simulate([s], seeds=2)
    per = out.runs
    assert out.verdicts[0].min_frh_mm == pytest.approx(min(r.min_frh_mm for r in per))
    assert per[0].min_frh_mm == pytest.approx(float((out.sim["frh"][0] * 1e3).min()))
    assert per[0].min_rrh_mm == pytest.approx(float((out.sim["rrh"][0] * 1e3).min()))
