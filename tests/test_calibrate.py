"""``ridecalc calibrate``: synthetic logs made from the model with a known truth, recovered within
the reported intervals; keys the log cannot see held; confounded keys warned; bad logs refused."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from conftest import CONFIGS
from typer.testing import CliRunner

import ridecalc
from ridecalc.analysis import calibration
from ridecalc.analysis.setups import with_values
from ridecalc.cli import app
from ridecalc.input import keys as keymod

runner = CliRunner()
TRUTH = {"aero.correlation.czs_scale": 0.95, "suspension.rear.spring_n_per_mm": 560.0}
OFFSETS = (1.2, -0.8)


def write_log(path, ch):
    lines = ['"Format","MoTeC CSV File"', '"Comment","synthetic"', "", "",
             '"Time","Ground Speed","Ride Height Front","Ride Height Rear"', '"s","km/h","mm","mm"', "", ""]
    lines += [f"{t:.3f},{v:.4f},{f:.5f},{r:.5f}" for t, v, f, r in
              zip(ch["t_s"], ch["speed_kph"], ch["frh_mm"], ch["rrh_mm"])]
    path.write_text("\n".join(lines) + "\n")
    return path


def logged_setup(tmp_path, ch, name="logged.yaml"):
    log = write_log(tmp_path / "run.csv", ch)
    p = tmp_path / name
    p.write_text(f"car: {CONFIGS / 'setup1_baseline.yaml'}\nname: logged\n"
                 f"manoeuvre: {{type: log, file: {log}, speed: Ground Speed, frh: Ride Height Front, "
                 "rrh: Ride Height Rear}\n")
    return p


@pytest.fixture(scope="module")
def truth_log(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cal")
    base = ridecalc.load_setup(CONFIGS / "setup1_baseline.yaml")
    truth = with_values(base, TRUTH, "truth")
    t, v = calibration.straight_line_speeds()
    ch = calibration.synthetic_run(truth, t, v, *OFFSETS, noise_mm=0.3, seed=4)
    return logged_setup(tmp, ch), ch


def test_the_truth_is_recovered_within_the_reported_intervals(truth_log):
    path, _ = truth_log
    r = ridecalc.calibrate(ridecalc.load_setup(path), fit=[*TRUTH, "log.frh_offset_mm", "log.rrh_offset_mm"])
    c = r.data
    truth = TRUTH | {"log.frh_offset_mm": OFFSETS[0], "log.rrh_offset_mm": OFFSETS[1]}
    for key, true in truth.items():
        assert key in c.fitted
        assert abs(c.value[key] - true) <= c.ci95[key], (key, c.value[key], c.ci95[key])
        assert c.ci95[key] < 0.05 * max(abs(true), 1.0)   # and the interval is informative
    # the fit leaves the noise: 0.3 mm RMS on each ride height (0.5 and 1.0 mm before)
    for a in ("frh", "rrh"):
        assert r.summary["rms_after_mm"][a] == pytest.approx(0.3, abs=0.03)
        assert r.summary["rms_before_mm"][a] > r.summary["rms_after_mm"][a] + 0.15
    # the calibrated setup reproduces the fitted figures
    s = r.extra["setup"]
    assert s.aero.correlation.czs_scale == pytest.approx(c.value["aero.correlation.czs_scale"], rel=1e-12)
    assert s.manoeuvre.frh_offset_mm == pytest.approx(c.value["log.frh_offset_mm"], rel=1e-12)


def test_only_steady_samples_are_used():
    t, v = calibration.straight_line_speeds(holds_kph=(100, 200), hold_s=5.0, ramp_m_s2=3.0)
    run = calibration.logs.LoggedRun("x", "CSV", t, v / 3.6, np.zeros_like(t), None)
    used = calibration.steady(run)
    accel = np.gradient(v / 3.6, t)
    assert not used[np.abs(accel) > 1.0].any()            # never on a ramp of 3 m/s^2
    assert used[(np.abs(v - 200) < 1e-9)].mean() > 0.8     # most of a hold, less its smoothing window's ends
    assert not used[v < calibration.MIN_SPEED_KPH].any()


def test_a_key_the_log_cannot_see_is_held_and_confounded_keys_are_warned(truth_log):
    path, _ = truth_log
    s = ridecalc.load_setup(path)
    # a damper has no quasi-static effect; a static height and the logger's offset are one shift
    r = ridecalc.calibrate(s, fit=["suspension.front.damper.bump_n_s_per_mm", "static_ride_height_mm.front",
                                   "log.frh_offset_mm", "aero.correlation.czs_scale"])
    c = r.data
    assert "suspension.front.damper.bump_n_s_per_mm" not in c.fitted
    assert c.value["suspension.front.damper.bump_n_s_per_mm"] == s.suspension.front.damper.bump_n_s_per_mm
    assert c.unseen["suspension.front.damper.bump_n_s_per_mm"] == 0.0
    i, j = c.fitted.index("static_ride_height_mm.front"), c.fitted.index("log.frh_offset_mm")
    assert abs(c.correlation[i, j]) > calibration.CORRELATED
    text = "\n".join(r.notes)
    assert "cannot be told apart by this log" in text and "this log cannot see it" in text


def test_cli_table_json_plot_and_a_setup_of_the_fitted_keys(truth_log, tmp_path):
    path, _ = truth_log
    out, pic = tmp_path / "cal.yaml", tmp_path / "cal.png"
    res = runner.invoke(app, ["calibrate", str(path), "--fit", "aero.correlation.czs_scale", "--fit",
                              "log.rrh_offset_mm=-5:5", "-o", str(out), "--plot", str(pic), "-f", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert set(doc["summary"]["values"]) == {"aero.correlation.czs_scale", "log.rrh_offset_mm"}
    assert [r["key"] for r in doc["rows"]] == ["aero.correlation.czs_scale", "log.rrh_offset_mm"]
    written = yaml.safe_load(out.read_text())
    assert set(written) == {"car", "name", "aero", "manoeuvre"}
    assert set(written["manoeuvre"]) == {"rrh_offset_mm"} and set(written["aero"]) == {"correlation"}
    again = ridecalc.load_setup(out)
    assert again.manoeuvre.type == "log" and again.manoeuvre.rrh_offset_mm == pytest.approx(
        doc["summary"]["values"]["log.rrh_offset_mm"], rel=1e-9)
    # solve against the log with the calibrated setup: its RRH offset is taken off the log
    solved = runner.invoke(app, ["solve", str(out), "-f", "json"])
    assert solved.exit_code == 0, solved.output
    assert pic.read_bytes()[:4] == b"\x89PNG"


def test_correlation_keys_are_the_maps_scaled(simple_car, tmp_path):
    """Constant aero and linear springs: CzS x 1.2 through aero.correlation is the map x 1.2 (the
    ride heights by hand follow), CdS x 0.9 the drag x 0.9, +3 points the balance + 0.03."""
    plain = ridecalc.solve(ridecalc.load_setup(simple_car(czs=1.8, cds=0.9, bal=0.43)), speeds_kph=[100, 200, 250])
    scaled_path = tmp_path / "scaled.yaml"
    base = simple_car()  # CzS 1.5, CdS 1, 40 % (overwrites the maps: the plain result is computed already)
    scaled_path.write_text(base.read_text() + "  correlation: {czs_scale: 1.2, cds_scale: 0.9, "
                                              "balance_shift_pct: 3.0}\n")
    text = scaled_path.read_text()
    assert "aero:" in text
    scaled = ridecalc.solve(ridecalc.load_setup(_into_aero(scaled_path)), speeds_kph=[100, 200, 250])
    for col in ("frh_mm", "rrh_mm", "downforce_n", "drag_n", "balance_front_pct"):
        np.testing.assert_allclose(getattr(scaled, col), getattr(plain, col), rtol=1e-9, atol=1e-9)


def _into_aero(path):
    """Move the appended correlation line under the aero: mapping of the simple car."""
    lines = path.read_text().splitlines()
    corr = lines.pop()
    i = next(k for k, line in enumerate(lines) if line.startswith("aero:"))
    lines.insert(i + 1, corr)
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("fit, extra, said", [
    (["nope.key"], [], "no such key"),
    (["aero.czs.file"], [], "map's own keys"),
    (["aero.correlation.czs_scale=2:1"], [], "LO < HI"),
    (["aero.correlation.czs_scale", "aero.correlation.czs_scale"], [], "each key once"),
])
def test_bad_fits_are_one_line_and_exit_2(truth_log, fit, extra, said):
    path, _ = truth_log
    res = runner.invoke(app, ["calibrate", str(path), *[a for f in fit for a in ("--fit", f)], *extra])
    assert res.exit_code == 2, res.output
    assert said in res.output and "Traceback" not in res.output


def test_bad_logs_are_refused_with_the_reason(tmp_path):
    t = np.arange(0, 5, 0.05)
    short = {"t_s": t, "speed_kph": np.full(t.size, 150.0), "frh_mm": np.full(t.size, 10.0),
             "rrh_mm": np.full(t.size, 20.0)}
    res = runner.invoke(app, ["calibrate", str(logged_setup(tmp_path, short)), "--fit", "log.frh_offset_mm"])
    assert res.exit_code == 2 and "calibrating needs 10 s" in res.output
    t = np.arange(0, 30, 0.05)
    ramp = {"t_s": t, "speed_kph": 40 + 8 * t, "frh_mm": np.full(t.size, 10.0), "rrh_mm": np.full(t.size, 20.0)}
    res = runner.invoke(app, ["calibrate", str(logged_setup(tmp_path, ramp)), "--fit", "log.frh_offset_mm"])
    assert res.exit_code == 2 and "steady samples" in res.output
    res = runner.invoke(app, ["calibrate", str(CONFIGS / "setup1_baseline.yaml"), "--fit", "log.frh_offset_mm"])
    assert res.exit_code == 2 and "calibrate needs a log" in res.output
    res = runner.invoke(app, ["calibrate", str(CONFIGS / "setup1_baseline.yaml"), "--fit", "log.frh_offset_mm",
                              "--log", str(tmp_path / "run.csv"), "--speed", "Ground Speed"])
    assert res.exit_code == 2 and "no ride-height channel" in res.output


def test_the_bundled_synthetic_example_recovers_its_truth():
    """configs/setup1_logged.yaml: benchmarks/make_synthetic_log.py's truth within the intervals."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("mk", CONFIGS.parent / "benchmarks" / "make_synthetic_log.py")
    mk = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mk)
    r = ridecalc.calibrate(ridecalc.load_setup(CONFIGS / "setup1_logged.yaml"),
                           fit=[*mk.TRUTH, "log.frh_offset_mm", "log.rrh_offset_mm"])
    truth = mk.TRUTH | {"log.frh_offset_mm": mk.OFFSETS_MM[0], "log.rrh_offset_mm": mk.OFFSETS_MM[1]}
    for key, true in truth.items():
        assert abs(r.summary["values"][key] - true) <= r.summary["ci95"][key], key


def porpoising_log(tmp_path, exponent, lag, known_lag=None):
    """A log of #2 with a chosen decay exponent and aero lag (the time domain on the default
    150-300 kph ramp, 0.3 mm noise) and a setup naming it (the lag set to ``known_lag`` if given)."""
    base = ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml")
    truth = with_values(base, dict(zip(calibration.PORPOISING_KEYS, [exponent, lag])), "truth")
    sim = ridecalc.simulate(truth)
    rng = np.random.default_rng(2)
    ch = {"t_s": sim.time_s, "speed_kph": sim.speed_kph, "frh_mm": sim.frh_mm + rng.normal(0, 0.3, sim.frh_mm.size),
          "rrh_mm": sim.rrh_mm + rng.normal(0, 0.3, sim.rrh_mm.size)}
    log = write_log(tmp_path / "run.csv", ch)
    p = tmp_path / "pp.yaml"
    lag_line = f"aero: {{unsteady: {{time_constant_s: {known_lag}}}}}\n" if known_lag is not None else ""
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\nname: logged\nmanoeuvre: {{type: log, file: {log}, "
                 f"speed: Ground Speed, frh: Ride Height Front, rrh: Ride Height Rear}}\n{lag_line}")
    return p


@pytest.mark.parametrize("exponent, lag, key", [(5.0, 0.05, "aero.decay.exponent"),
                                                (8.5, 0.03, "aero.decay.exponent"),
                                                (7.0, 0.045, "aero.unsteady.time_constant_s")])
def test_porpoising_calibration_recovers_one_key(tmp_path, exponent, lag, key):
    """The exponent from the bundled 7 with the lag known, or the lag from the bundled 0.03 s with
    the exponent known: within 10 %, the onset matched."""
    p = porpoising_log(tmp_path, exponent, lag, known_lag=lag if key == "aero.decay.exponent" else None)
    out = tmp_path / "fitted.yaml"
    res = runner.invoke(app, ["calibrate", str(p), "--porpoising", "--fit", key, "-f", "json", "-o", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)["summary"]
    assert doc["value"][key] == pytest.approx(exponent if key == "aero.decay.exponent" else lag, rel=0.10)
    assert abs(doc["after"]["onset_kph"] - doc["logged"]["onset_kph"]) < calibration.ONSET_SCALE_KPH
    assert doc["margin_kph"] is not None and doc["margin_kph"] < 0     # it porpoises below its top speed
    fitted = ridecalc.load_setup(out)
    assert keymod.get(fitted.model_dump(), key) == pytest.approx(doc["value"][key], rel=1e-9)


def test_porpoising_calibration_of_two_keys_says_what_the_log_cannot_tell(tmp_path):
    """Exponent and lag together from one ramp: the onset and the frequency are matched; along the
    ridge where both move the onset alike (onset 282 kph at 5/0.05 s, 281 at 6/0.04 s, 282 at
    7/0.02 s) the log cannot pin them, and the report says so instead of claiming the truth."""
    p = porpoising_log(tmp_path, 5.0, 0.05)
    res = runner.invoke(app, ["calibrate", str(p), "--porpoising", "-f", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    s = doc["summary"]
    assert abs(s["after"]["onset_kph"] - s["logged"]["onset_kph"]) < 3.0
    assert abs(s["after"]["freq_hz"] - s["logged"]["freq_hz"]) < 0.3
    close = all(s["value"][k] == pytest.approx(t, rel=0.10)
                for k, t in (("aero.decay.exponent", 5.0), ("aero.unsteady.time_constant_s", 0.05)))
    assert close or (s["unresolved"] and any("cannot tell" in n for n in doc["notes"]))
    for key in s["keys"]:
        lo, hi = s["equally_good"][key]
        assert lo <= s["value"][key] <= hi


def test_porpoising_needs_a_log_that_porpoises(truth_log):
    path, _ = truth_log
    res = runner.invoke(app, ["calibrate", str(path), "--porpoising"])
    assert res.exit_code == 2 and "does not porpoise" in res.output


def test_what_the_fit_cannot_say_is_said(truth_log, tmp_path):
    """One held speed cannot pin a scale and two offsets (no interval, said); a key stuck at its
    bound is said; a fit that leaves a bias is said; a constant-speed log on a bin's edge works."""
    t = np.arange(0, 30, 0.05)
    base = ridecalc.load_setup(CONFIGS / "setup1_baseline.yaml")
    truth = with_values(base, TRUTH, "truth")
    ch = calibration.synthetic_run(truth, t, np.full(t.size, 200.0), *OFFSETS, noise_mm=0.3, seed=5)
    r = ridecalc.calibrate(ridecalc.load_setup(logged_setup(tmp_path, ch)),
                           fit=["aero.correlation.czs_scale", "log.frh_offset_mm", "log.rrh_offset_mm"])
    c = r.data
    assert set(c.undetermined) == {"aero.correlation.czs_scale", "log.frh_offset_mm", "log.rrh_offset_mm"}
    assert all(np.isinf(c.ci95[k]) for k in c.undetermined)
    assert any("cannot determine them together" in n for n in r.notes)
    path, _ = truth_log
    s = ridecalc.load_setup(path)
    r = ridecalc.calibrate(s, fit=["aero.correlation.czs_scale", "suspension.rear.spring_n_per_mm=480:600"])
    assert r.data.at_bound == ["suspension.rear.spring_n_per_mm"]
    assert [row[-1] for row in r.rows] == ["fitted", "at its bound"]
    notes = "\n".join(r.notes)
    assert "ended at the end of its range" in notes and "what is left is systematic" in notes   # offsets unfitted
    with pytest.raises(calibration.InputError, match="whole-number key"):
        ridecalc.calibrate(s, fit=["road.roughness.seed"])
    with pytest.raises(calibration.InputError, match="within \\+-100 mm"):
        ridecalc.calibrate(s, fit=["log.frh_offset_mm=150:200"])
    alias = ridecalc.calibrate(s, fit={"manoeuvre.frh_offset_mm": (-5, 5)})
    assert alias.data.fitted == ["log.frh_offset_mm"] and alias.data.unknowns[0].low == -5
