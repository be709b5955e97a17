"""The point-mass lap against closed forms, the track's independence of its sampling, and the
paper's Table 1 on the bundled setups."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.analysis import point_mass_lap as lapmod
from ridecalc.analysis import lap_time
from ridecalc.cli import app
from ridecalc.input.config import load_setup
from ridecalc.input.mapfile import read_track

G = lapmod.G
runner = CliRunner()
SAKHIR = CONFIGS / "tracks" / "sakhir_raceline.csv"
PAPER_S = {"setup1_baseline": 99.79, "setup2_porpoising": 100.82, "setup3_raised_5_10": 100.32,
           "setup4_raised_10_20": 100.71}


def car(mass=700.0, power_w=400e3, eta=0.9, mu=1.5, k=0.0, brake_g=4.0, crr=0.0, czs_half_rho=0.0,
        cds_half_rho=0.0):
    """A point mass with downforce c v^2 and drag d v^2 (constant coefficients)."""
    v = np.linspace(0.0, 120.0, 241)
    return lapmod.LapCar(mass, power_w, eta, mu, k, brake_g, crr, v, czs_half_rho * v ** 2, cds_half_rho * v ** 2)


def circle(radius, n=3000):
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return radius * np.cos(a), radius * np.sin(a)


def test_circle_at_the_closed_form_cornering_speed_with_downforce():
    """m v^2 / R = mu (m g + c v^2)  =>  v^2 = mu m g / (m / R - mu c); lap time 2 pi R / v."""
    R, m, mu, c = 120.0, 700.0, 1.5, 1.8
    tr = lapmod.track_from_xy(*circle(R))
    # the race line's spline (a knot every 10 m) follows the circle to 0.1 %
    np.testing.assert_allclose(np.abs(tr.curvature_1_m), 1 / R, rtol=1e-3)
    res = lapmod.lap(tr, car(mass=m, mu=mu, czs_half_rho=c))
    v = np.sqrt(mu * m * G / (m / R - mu * c))
    np.testing.assert_allclose(res.speed_m_s, v, rtol=1e-3)
    assert res.lap_time_s == pytest.approx(2 * np.pi * R / v, rel=1e-3)


def test_load_sensitivity_lowers_the_cornering_speed_as_the_closed_form_says():
    """mu = mu0 (1 - k (N / m g - 1)) with no downforce is mu0 on the circle: no effect; with
    downforce c v^2 the balance m v^2 / R = mu(N) N is a quadratic in v^2."""
    R, m, mu0, k, c = 150.0, 700.0, 1.5, 0.1, 2.0
    res = lapmod.lap(lapmod.track_from_xy(*circle(R)), car(mass=m, mu=mu0, k=k, czs_half_rho=c))
    v2 = res.speed_m_s.mean() ** 2
    n = m * G + c * v2
    assert m * v2 / R == pytest.approx(mu0 * (1 - k * (n / (m * G) - 1)) * n, rel=1e-3)
    # and it is below the speed without load sensitivity
    assert v2 < mu0 * m * G / (m / R - mu0 * c)


def test_top_speed_on_a_straight_from_power_and_drag():
    """P eta / v = d v^2  =>  v = (P eta / d)^(1/3), reached on a long straight."""
    P, eta, d = 400e3, 0.9, 0.66
    tr = lapmod.track_from_curvature(np.array([0.0, 60_000.0]), np.array([0.0, 0.0]), step_m=5.0)
    res = lapmod.lap(tr, car(power_w=P, eta=eta, cds_half_rho=d))
    # (the lap starts at the bisection's cap, 450 kph, and slows to the top speed 60 km later)
    assert res.speed_m_s[-1] == pytest.approx((P * eta / d) ** (1 / 3), rel=1e-3)


def test_braking_distance_at_constant_deceleration():
    """Into a hairpin (almost a stop) with the brakes' limit below the grip: v^2 = v0^2 + 2 a d
    at a distance d before it, a = braking_limit_g g."""
    s = np.arange(0.0, 4000.0 + 1e-9, 1.0)
    kappa = np.where(np.abs(s - 2000.0) < 1.0, 5.0, 0.0)  # 0.2 m radius at 2000 m
    tr = lapmod.track_from_curvature(s, kappa, step_m=1.0)
    res = lapmod.lap(tr, car(mu=1.5, brake_g=1.0, power_w=1e8))
    apex = int(np.argmin(res.speed_m_s))
    # on the straight before the apex's own step (where the curvature rises into the hairpin and the
    # cornering force takes grip) the brakes work at their limit: v^2 grows by 2 a d over d
    i0 = apex - 1
    v0 = res.speed_m_s[i0]
    assert res.speed_m_s[apex] < v0
    for d in (50.0, 200.0, 400.0):
        i = i0 - int(round(d / tr.step_m))
        assert res.speed_m_s[i] == pytest.approx(np.sqrt(v0 ** 2 + 2 * 1.0 * G * d), rel=1e-4)


@pytest.fixture(scope="module")
def sakhir():
    _, x, y = read_track(SAKHIR)
    return x, y, load_setup(CONFIGS / "setup1_baseline.yaml")


def test_lap_time_does_not_depend_on_where_the_loop_starts(sakhir):
    """Within 0.05 s (the spline's knots move with the first point, by up to 10 m)."""
    x, y, s = sakhir
    c = lap_time.lap_car(s)
    t0 = lapmod.lap(lapmod.track_from_xy(x, y), c).lap_time_s
    for shift in (137, 611):
        t = lapmod.lap(lapmod.track_from_xy(np.roll(x, shift), np.roll(y, shift)), c).lap_time_s
        assert t == pytest.approx(t0, abs=0.05)


def test_lap_time_does_not_depend_on_the_sampling_of_the_line(sakhir):
    """The race line resampled every 1, 2 and 5 m along its polyline: within 0.05 s."""
    x, y, s = sakhir
    c = lap_time.lap_car(s)
    seg = np.hypot(np.diff(np.append(x, x[0])), np.diff(np.append(y, y[0])))
    u = np.concatenate([[0.0], np.cumsum(seg)])
    times = []
    for d in (1.0, 2.0, 5.0):
        q = np.arange(0.0, u[-1], d)
        xs, ys = np.interp(q, u, np.append(x, x[0])), np.interp(q, u, np.append(y, y[0]))
        times.append(lapmod.lap(lapmod.track_from_xy(xs, ys), c).lap_time_s)
    assert np.ptp(times) < 0.05


@pytest.fixture(scope="module")
def table1():
    out = {}
    for n in PAPER_S:
        s = load_setup(CONFIGS / f"{n}.yaml")
        out[n] = lap_time.lap_of(s, lap_time.track_of(s))
    return out


def test_table1_calibrated_baseline_and_the_raised_setups(table1):
    """#1 within 1 s of the paper's 1:39.79 (its grip is calibrated on it); #3 and #4, run
    unchanged, within 0.3 s of the paper's gaps; #4 slower than #3, both slower than #1."""
    t = {n: o.lap.lap_time_s for n, o in table1.items()}
    assert abs(t["setup1_baseline"] - PAPER_S["setup1_baseline"]) < 1.0
    for n in ("setup3_raised_5_10", "setup4_raised_10_20"):
        gap, paper = t[n] - t["setup1_baseline"], PAPER_S[n] - PAPER_S["setup1_baseline"]
        assert abs(gap - paper) < 0.3
    assert t["setup1_baseline"] < t["setup3_raised_5_10"] < t["setup4_raised_10_20"]


def test_table1_porpoising_costs_setup2_and_only_setup2(table1):
    """#2 porpoises on the lap and loses time to it; #1 and #4 do not porpoise; #3 only at the
    end of the straights (the paper's Figure 34), at top speed."""
    o2 = table1["setup2_porpoising"]
    assert o2.stretches and o2.time_lost_s > 0.02
    assert o2.lap.lap_time_s > table1["setup1_baseline"].lap.lap_time_s
    assert not table1["setup1_baseline"].stretches and not table1["setup4_raised_10_20"].stretches
    o3 = table1["setup3_raised_5_10"]
    v = o3.lap.speed_m_s * 3.6
    for p in o3.stretches:
        inside = (o3.lap.track.s_m >= p.start_m) & (o3.lap.track.s_m <= p.end_m)
        assert v[inside].max() > 270.0
    assert max(p.peak_accel_g for p in o2.stretches) > 1.0    # the driver feels it


def test_lap_cli_and_trace(tmp_path):
    out = tmp_path / "lap.csv"
    r = runner.invoke(app, ["lap", str(CONFIGS / "setup1_baseline.yaml"), "--no-time-domain", "-f", "json",
                            "-o", str(out)])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)["summary"]
    assert summary["lap_time"].startswith("1:39") and len([k for k in summary if k.startswith("sector_")]) == 3
    lines = out.read_text().splitlines()
    assert lines[0].startswith("distance_m,time_s,speed_kph")
    assert sum(summary[f"sector_{k}_s"] for k in (1, 2, 3)) == pytest.approx(summary["lap_time_s"])


@pytest.mark.parametrize("text, msg", [("a,b\n1,2\n", "needs the columns"),
                                       ("x_m,y_m\n0,0\n1,1\n", "at least 10 points"),
                                       ("x_m,y_m\n" + "0,0\n" * 12, "coincide"),
                                       ("distance_m,curvature_1_per_m\n" + "".join(f"{i},0\n" for i in (3, 2) * 6),
                                        "must increase")])
def test_bad_track_files(tmp_path, text, msg):
    p = tmp_path / "t.csv"
    p.write_text(text)
    r = runner.invoke(app, ["lap", str(CONFIGS / "setup1_baseline.yaml"), "--track", str(p), "--no-time-domain"])
    assert r.exit_code == 2 and msg in r.stderr and "Traceback" not in r.stderr


def test_compare_has_a_lap_time_figure_and_fail_if_on_it():
    a, b = str(CONFIGS / "setup1_baseline.yaml"), str(CONFIGS / "setup3_raised_5_10.yaml")
    r = runner.invoke(app, ["compare", a, b, "--no-time-domain", "-f", "json", "--fail-if", "delta.lap_time_s > 0.2"])
    assert r.exit_code == 1, r.output       # raising by 5/10 mm costs about half a second
    rows = {row["figure"]: row for row in json.loads(r.stdout)["rows"]}
    s1, s3 = (load_setup(p) for p in (a, b))
    quick = [lap_time.lap_of(s, lap_time.track_of(s), time_domain=False).lap.lap_time_s for s in (s1, s3)]
    assert rows["lap_time_s"]["a"] == pytest.approx(quick[0]) and rows["lap_time_s"]["b"] == pytest.approx(quick[1])


def test_sweep_objective_laptime_picks_the_fastest_safe_point():
    r = runner.invoke(app, ["sweep", str(CONFIGS / "setup2_porpoising.yaml"), "--front", "4:8:4", "--rear", "8:12:4",
                            "--no-time-domain", "--objective", "laptime", "-f", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    rows = doc["rows"]
    ok = [row for row in rows if row["eligible"]]
    best = [row for row in rows if row["recommended"]]
    assert doc["summary"]["objective"] == "laptime"
    if best:
        assert best[0]["lap_time_s"] == min(row["lap_time_s"] for row in ok)


def test_python_api_lap():
    import ridecalc

    r = ridecalc.lap(CONFIGS / "setup1_baseline.yaml", time_domain=False)
    assert r.summary["lap_time"].startswith("1:39") and r.columns[:3] == ("distance_m", "time_s", "speed_kph")
    assert r.distance_m[-1] < r.summary["track_length_m"]


def test_the_lap_is_converged_in_its_step(sakhir):
    """Each step integrated to second order (and each apex on a point): the lap at 2, 1 and 0.5 m
    within 0.01 s of each other and of 0.25 m, for the baseline and the raised car alike."""
    x, y, _ = sakhir
    for name in ("setup1_baseline", "setup4_raised_10_20"):
        c = lap_time.lap_car(load_setup(CONFIGS / f"{name}.yaml"))
        t = {d: lapmod.lap(lapmod.track_from_xy(x, y, step_m=d), c).lap_time_s for d in (2.0, 1.0, 0.5, 0.25)}
        assert max(t.values()) - min(t.values()) < 0.01, t


def test_euler_in_v2_is_what_made_the_lap_long():
    """A constant force over a step gives v^2 linear in distance: on a straight from rest with
    drag only (F = -d v^2) the exact speed is v0 exp(-d s / m); the passes follow it to 1e-4 (Euler misses by 3 % at 2 km)."""
    m, d = 600.0, 0.5
    tr = lapmod.track_from_curvature(np.array([0.0, 2000.0]), np.array([0.0, 0.0]), step_m=20.0)
    v0 = lapmod.SPEED_CAP_M_S
    c = car(power_w=0.0, cds_half_rho=d, mass=m, crr=0.0)
    res = lapmod.lap(tr, c)
    s = tr.s_m[1:]
    assert res.speed_m_s[1:] == pytest.approx(v0 * np.exp(-d * s / m), rel=1e-4)  # the drag table: 5e-5; Euler: 3 % at 2 km


def test_a_curvature_track_without_a_closing_row_closes_itself():
    s = np.arange(0.0, 1000.0, 2.0)  # 0 to 998 m: the lap closes from 998 m back to 0
    kappa = 0.01 * np.sin(2 * np.pi * s / 1000.0)
    assert lapmod.track_from_curvature(s, kappa).length_m == pytest.approx(1000.0)
    closed = np.append(s, 1000.0), np.append(kappa, kappa[0])  # the same with its closing row
    assert lapmod.track_from_curvature(*closed).length_m == pytest.approx(1000.0)


def test_no_road_porpoising_costs_nothing(table1):
    for name in ("setup1_baseline", "setup3_raised_5_10", "setup4_raised_10_20"):
        o = table1[name]
        assert not o.stretches and o.time_lost_s == 0.0 and o.lap.lap_time_s == o.quasi_static.lap_time_s


def test_the_lap_says_where_the_plank_touches_and_how_low_it_runs_under_braking(table1):
    o = table1["setup1_baseline"]
    low = o.lowest_mm()
    assert low["min_frh_braking_mm"] >= low["min_frh_mm"] - 1e-9  # the braking zones are part of the lap
    assert low["min_frh_mm"] == pytest.approx(float(o.channels()["frh_mm"].min()))
    touch = o.plank_contacts
    assert touch is not None and all(b >= a for a, b in touch)
    # the plank touches where the floor is at the ground: the lowest front height is at or below 0 then
    assert bool(touch) == (low["min_frh_mm"] <= 0.5 or low["min_rrh_mm"] <= 0.5)
    rows = dict(report_rows(o))
    assert rows["plank_contacts"] == len(touch)
    assert rows["plank_contact_m"] == pytest.approx(sum(b - a for a, b in touch))


def report_rows(o):
    from ridecalc.output import report

    return report.lap_report(o).rows


def test_a_lap_faster_than_the_declared_top_speed_is_said(tmp_path):
    """The car's verdicts stop at its top_speed_kph (the ramp and the sweep 10 kph past it): #1
    reaches 298.5 kph at Sakhir, a note at 290 and a warning when the setup says 270."""
    import ridecalc

    p = tmp_path / "slow.yaml"
    p.write_text(f"car: {CONFIGS / 'setup1_baseline.yaml'}\ntop_speed_kph: 270\n")
    slow = ridecalc.lap(p, time_domain=False)
    assert any("faster than the setup's top_speed_kph 270" in w for w in slow.report.warnings)
    ok = ridecalc.lap(CONFIGS / "setup1_baseline.yaml", time_domain=False)
    assert not any("top_speed_kph" in w for w in ok.report.warnings)
    assert any("faster than the setup's top_speed_kph 290" in n for n in ok.report.notes)
