"""Aero data as engineers have it: run lists in their own column names and units, front and rear
coefficients instead of a CzS map and a balance map."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CONFIGS, ROOT
from typer.testing import CliRunner

from ridecalc.analysis import runs
from ridecalc.cli import app
from ridecalc.input.config import load_setup

runner = CliRunner()
F1 = CONFIGS / "setup_f1_scan.yaml"


def _poly(f, r):
    """A CzS surface [m^2] that the Eq. 2 fit holds exactly (a cubic in FRH, RRH in mm)."""
    return 3.2 + 0.02 * f - 0.004 * r + 1e-4 * f * r - 3e-4 * f ** 2 + 2e-5 * r ** 2


def test_axle_coefficients_in_metres_give_the_maps_they_stand_for(tmp_path):
    """Front = 0.45 T and rear = 0.55 T in a run list (metres, its own names, an extra column): the
    same downforce as a CzS map of T with a balance map of 0.45, at every speed."""
    rng = np.random.default_rng(1)
    f, r = rng.uniform(2, 30, 60), rng.uniform(20, 60, 60)
    t = _poly(f, r)
    lines = ["hRideF,junk,hRideR,CLiftBodyF,CLiftBodyR"] + [
        f"{a / 1000:.9f},7,{b / 1000:.9f},{0.45 * c:.12f},{0.55 * c:.12f}" for a, b, c in zip(f, r, t)]
    (tmp_path / "runs.csv").write_text("\n".join(lines) + "\n")
    tidy = ["frh_mm,rrh_mm,czs_m2,balance_front"] + [f"{a:.9f},{b:.9f},{c:.12f},0.45" for a, b, c in zip(f, r, t)]
    (tmp_path / "tidy.csv").write_text("\n".join(tidy) + "\n")
    car = CONFIGS / "gp2_car.yaml"
    base = f"car: {car}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\n"
    (tmp_path / "a.yaml").write_text(base + "aero:\n  czs: null\n  balance: null\n  axles:\n"
                                     f"    file: {tmp_path / 'runs.csv'}\n"
                                     "    columns: {frh: hRideF, rrh: hRideR, front: CLiftBodyF, rear: CLiftBodyR}\n"
                                     "    ride_height_unit: m\n")
    (tmp_path / "b.yaml").write_text(base + f"aero:\n  czs: {{file: {tmp_path / 'tidy.csv'}, values: absolute}}\n"
                                     f"  balance: {{file: {tmp_path / 'tidy.csv'}, values: absolute}}\n")
    sp = np.arange(0.0, 291.0, 10.0)
    _, ra = runs.solve([load_setup(tmp_path / "a.yaml")], sp)
    _, rb = runs.solve([load_setup(tmp_path / "b.yaml")], sp)
    for k in ("frh", "rrh", "aero_f", "aero_r"):
        np.testing.assert_allclose(ra[k], rb[k], rtol=1e-7, atol=1e-9)  # the files hold 12 digits


def test_the_bundled_f1_scan_setup():
    r = runner.invoke(app, ["map", str(F1), "-f", "json"])
    assert r.exit_code == 0, r.output
    rows = {(row["map"], row["item"]): row["value"] for row in json.loads(r.stdout)["rows"]}
    assert rows[("czs", "points")] == 252
    assert rows[("czs", "frh_min_mm")] == pytest.approx(-23.354331) and rows[("czs", "rrh_max_mm")] == pytest.approx(132.789418)
    # the Eq. 2 fit through noisy data: residuals of a few per cent of CzS ~ 4 m^2, not zero
    assert 0.005 < rows[("czs", "fit_rms_residual")] < 0.2
    s = load_setup(F1)
    _, res = runs.solve([s], [0.0, 250.0])
    assert res.converged.all() and 0.40 < res.balance_front[0, 1] < 0.50


def test_a_run_list_names_a_missing_column(tmp_path):
    text = F1.read_text().replace("front: CLiftBodyF", "front: CLiftFront")
    p = tmp_path / "bad.yaml"
    p.write_text(text.replace("car: gp2_car.yaml", f"car: {CONFIGS / 'gp2_car.yaml'}").replace(
        "../aero_maps/", f"{CONFIGS.parent / 'aero_maps'}/"))
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 2 and "no column 'CLiftFront'" in r.stderr and "Traceback" not in r.stderr


def test_axles_or_maps_not_both(tmp_path):
    p = tmp_path / "both.yaml"
    p.write_text(F1.read_text().replace("  czs: null\n", "").replace("car: gp2_car.yaml",
                                                                     f"car: {CONFIGS / 'gp2_car.yaml'}").replace(
        "../aero_maps/", f"{CONFIGS.parent / 'aero_maps'}/"))
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 2 and "either axles" in r.stderr


def test_map_export_is_a_grid_ridecalc_reads_back(tmp_path):
    """The F1 scan's fitted maps exported on a 1 mm grid, then used as tidy maps: the same
    downforce and balance (a polynomial evaluated on a grid and re-fitted is the same polynomial)."""
    out = tmp_path / "grid.csv"
    r = runner.invoke(app, ["map", str(F1), "--export", str(out)])
    assert r.exit_code == 0, r.output
    head = out.read_text().splitlines()[0]
    assert head == "frh_mm,rrh_mm,czs_m2,cds_m2,balance_front"
    text = F1.read_text().replace("car: gp2_car.yaml", f"car: {CONFIGS / 'gp2_car.yaml'}")
    i = text.index("aero:")
    j = text.index("sweep:")
    maps = (f"aero:\n  axles: null\n  czs: {{file: {out}, values: absolute}}\n"
            f"  cds: {{file: {out}, values: absolute}}\n  balance: {{file: {out}, values: absolute}}\n")
    p = tmp_path / "back.yaml"
    p.write_text(text[:i] + maps + text[j:])
    sp = [100.0, 200.0, 280.0]
    _, a = runs.solve([load_setup(F1)], sp)
    _, b = runs.solve([load_setup(p)], sp)
    np.testing.assert_allclose(a["aero_f"] + a["aero_r"], b["aero_f"] + b["aero_r"], rtol=1e-6)
    np.testing.assert_allclose(a.balance_front, b.balance_front, rtol=1e-6)


# --- fits for scattered, noisy data ---------------------------------------------------------
def _scan(column: str):
    from ridecalc.input.mapfile import MapData, read_run_list

    f, r, v = read_run_list(CONFIGS.parent / "aero_maps" / "canopy_f1_rh_scan.csv",
                            {"frh": "hRideF", "rrh": "hRideR", "value": column}, "m")
    return MapData("scan", f, r, v["value"])


def test_polynomial_leave_one_out_is_the_refit_without_each_point():
    """The hat-matrix shortcut against 252 plain refits with numpy's least squares."""
    from ridecalc.physics import aero

    d = _scan("CLiftBodyR")
    err, how = aero.held_out(d, "polynomial")
    assert how == "leave-one-out"
    brute = np.empty(d.values.size)
    for i in range(d.values.size):
        keep = np.arange(d.values.size) != i
        s = aero.fit_polynomial(type(d)("x", d.frh_mm[keep], d.rrh_mm[keep], d.values[keep]))
        brute[i] = d.values[i] - float(s(d.frh_mm[i], d.rrh_mm[i]))
    # the refits scale to their own domain, the shortcut to the whole one: the same polynomial space
    np.testing.assert_allclose(err, brute, rtol=1e-6, atol=1e-9)


def test_rbf_surface_is_scipys_interpolator_and_its_held_out_error_is_a_refit():
    from scipy.interpolate import RBFInterpolator

    from ridecalc.physics import aero

    d = _scan("CLiftBodyF")
    choice = aero.FitChoice("rbf", "thin_plate_spline", 0.1)
    surf = aero.fit(d, choice)
    x0, x1, y0, y1 = surf.domain
    scale = np.array([x1 - x0, y1 - y0])
    pts = np.column_stack([d.frh_mm, d.rrh_mm])
    ref = RBFInterpolator((pts - [x0, y0]) / scale, d.values, kernel="thin_plate_spline", smoothing=0.1)
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(x0, x1, 500), rng.uniform(y0, y1, 500)])
    assert np.abs(surf(q[:, 0], q[:, 1]) - ref((q - [x0, y0]) / scale)).max() < 3e-4  # noise ~ 0.02
    err, how = aero.held_out(d, choice)
    assert how == "leave-one-out"
    for i in (0, 100, 251):
        keep = np.arange(d.values.size) != i
        one = RBFInterpolator((pts[keep] - [x0, y0]) / scale, d.values[keep], kernel="thin_plate_spline",
                              smoothing=0.1)
        assert err[i] == pytest.approx(d.values[i] - one(((pts[i] - [x0, y0]) / scale)[None])[0], abs=1e-9)


def test_map_says_which_fit_reproduces_held_out_points_better():
    """On the noisy F1 scan the smoothed rbf predicts left-out runs better than Eq. 2 for all three
    maps; on the smooth bundled GP2 grid it does not, and the report says so."""
    r = runner.invoke(app, ["map", str(F1), "-f", "json"])
    assert r.exit_code == 0, r.output
    rows = {(row["map"], row["item"]): row["value"] for row in json.loads(r.stdout)["rows"]}
    for q in ("czs", "cds", "balance"):
        assert rows[(q, "better_on_held_out_points")] == "rbf"
        assert rows[(q, "held_out_rms_rbf")] < rows[(q, "held_out_rms_polynomial")]
        # held out is harder than fitted: each is above the polynomial's own residual
        assert rows[(q, "held_out_rms_polynomial")] > rows[(q, "fit_rms_residual")]
    worst = [k for k in rows if k[0] == "czs" and k[1].startswith("worst at")]
    assert len(worst) == 3 and abs(rows[worst[0]]) == pytest.approx(rows[("czs", "fit_max_residual")])
    r = runner.invoke(app, ["map", str(CONFIGS / "setup1_baseline.yaml"), "-f", "json"])
    rows = {(row["map"], row["item"]): row["value"] for row in json.loads(r.stdout)["rows"]}
    assert rows[("czs", "better_on_held_out_points")] == "polynomial"


def test_an_rbf_setup_runs_everywhere_and_stays_near_the_polynomial(tmp_path):
    text = F1.read_text().replace("aero:\n", "aero:\n  fit: rbf\n  rbf: {kernel: thin_plate_spline, smoothing: 0.1}\n", 1)
    (tmp_path / "rbf.yaml").write_text(text.replace("car: gp2_car.yaml", f"car: {CONFIGS / 'gp2_car.yaml'}")
                                       .replace("../aero_maps", str(CONFIGS.parent / "aero_maps")))
    sp = np.arange(100.0, 291.0, 10.0)
    _, a = runs.solve([load_setup(tmp_path / "rbf.yaml")], sp)
    _, b = runs.solve([load_setup(F1)], sp)
    assert not np.allclose(a["frh"], b["frh"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(a["frh"], b["frh"], atol=1.5e-3)  # within 1.5 mm: both fit the same runs
    r = runner.invoke(app, ["solve", str(tmp_path / "rbf.yaml")])
    assert r.exit_code == 0, r.output


@pytest.mark.parametrize("args, says", [
    (["--fit", "spline"], "--fit 'spline': expected polynomial, cubic, linear, rbf"),
    (["--fit", "cubic", "--smoothing", "1"], "--kernel and --smoothing belong to --fit rbf"),
    (["--kernel", "gaussian"], "--kernel 'gaussian': expected thin_plate_spline"),
    (["--smoothing", "-1"], "--smoothing -1: expected 0 to 1000"),
])
def test_map_fit_options_are_checked(args, says):
    r = runner.invoke(app, ["map", str(F1)] + args)
    assert r.exit_code == 2 and says in r.output, r.output


def test_an_unknown_rbf_kernel_in_the_setup_names_its_key(tmp_path):
    text = F1.read_text().replace("aero:\n", "aero:\n  fit: rbf\n  rbf: {kernel: gaussian}\n", 1)
    (tmp_path / "bad.yaml").write_text(text.replace("car: gp2_car.yaml", f"car: {CONFIGS / 'gp2_car.yaml'}"))
    r = runner.invoke(app, ["check", str(tmp_path / "bad.yaml")])
    assert r.exit_code == 2 and "aero.rbf.kernel" in r.output, r.output


# --- VI-grade / Adams .aer --------------------------------------------------------------------
def _aer_text(frh, rrh, tables, speed="200", speed_unit="kmh", rho="1.225", rh_conv="1", length="mm"):
    """A .aer file written from the documented TeimOrbit layout: [UNITS] with (BASE) and (USER)
    tables, [TEST_CONDITIONS], then per force a (Z_DATA) column of RRH and (XY_DATA) rows."""
    out = ["$------------------------------------------------MDI_HEADER", "[MDI_HEADER]", "FILE_TYPE  =  'aer'",
           "FILE_VERSION  =  5", "FILE_FORMAT  =  'ASCII'", "(COMMENTS)", "{comment_string}", "'made by a test'",
           "$------------------------------------------------UNITS", "[UNITS]", "(BASE)",
           "{length  force  angle  mass  time}", f"'{length}'  'N'  'degree'  'kg'  'sec'", "(USER)",
           "{unit_type  length  force  angle  mass  time  conversion}", "'kmh'  1  0  0  0  -1  277.77778",
           f"'ride_height'  1  0  0  0  0  {rh_conv}", "[TEST_CONDITIONS]",
           f"reference_velocity  <{speed_unit}>  =  {speed}", f"reference_density  =  {rho}"]
    for block, name in (("FRONT_DOWNFORCE", "downforce"), ("REAR_DOWNFORCE", "downforce"), ("DRAG", "drag")):
        out += [f"$------------------------------------------------{block}", f"[{block}]", "(Z_DATA)",
                "{rear_ride_height  <ride_height>}"] + [f"{r:.9g}" for r in rrh]
        out += ["(XY_DATA)", f"{{front_ride_height  <ride_height>  {name}  <force>}}"]
        out += [f"{f:.9g}\t" + "\t".join(f"{v:.12g}" for v in row) for f, row in zip(frh, tables[block])]
    return "\n".join(out) + "\n"


def test_an_aer_map_gives_the_car_its_tidy_twin_gives(tmp_path):
    """Front, rear and drag forces at 200 kph and 1.225 kg/m^3 over FRH x RRH in metres (through
    the ride_height user unit): the same ride heights as the tidy map of CzS, CdS and balance
    those forces stand for, at every speed."""
    frh, rrh = np.arange(0.0, 31.0, 3.0), np.arange(10.0, 71.0, 6.0)
    ff, rr = np.meshgrid(frh, rrh, indexing="ij")
    q = 0.5 * 1.225 * (200 / 3.6) ** 2
    czs, bal, cds = _poly(ff, rr), 0.42 + 0.002 * ff - 0.001 * rr, 1.1 + 0.002 * ff + 0.001 * rr
    tables = {"FRONT_DOWNFORCE": czs * bal * q, "REAR_DOWNFORCE": czs * (1 - bal) * q, "DRAG": cds * q}
    (tmp_path / "car.aer").write_text(_aer_text(frh / 1000, rrh / 1000, tables, rh_conv="1000"))
    tidy = ["frh_mm,rrh_mm,czs_m2,cds_m2,balance_front"] + [
        f"{a:g},{b:g},{c:.12g},{d:.12g},{e:.12g}" for a, b, c, d, e in zip(ff.ravel(), rr.ravel(), czs.ravel(),
                                                                           cds.ravel(), bal.ravel())]
    (tmp_path / "tidy.csv").write_text("\n".join(tidy) + "\n")
    car = CONFIGS / "gp2_car.yaml"
    base = f"car: {car}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\n"
    (tmp_path / "a.yaml").write_text(base + "aero:\n  czs: null\n  cds: null\n  balance: null\n"
                                     f"  aer: {{file: {tmp_path / 'car.aer'}}}\n")
    t = tmp_path / "tidy.csv"
    (tmp_path / "b.yaml").write_text(base + f"aero:\n  czs: {{file: {t}, values: absolute}}\n"
                                     f"  cds: {{file: {t}, values: absolute}}\n"
                                     f"  balance: {{file: {t}, values: absolute}}\n")
    sp = np.arange(0.0, 291.0, 10.0)
    _, ra = runs.solve([load_setup(tmp_path / "a.yaml")], sp)
    _, rb = runs.solve([load_setup(tmp_path / "b.yaml")], sp)
    for k in ("frh", "rrh", "aero_f", "aero_r", "drag"):
        np.testing.assert_allclose(ra[k], rb[k], rtol=1e-7, atol=1e-9)
    r = runner.invoke(app, ["map", str(tmp_path / "car.aer"), "--at", "15,40", "-f", "json"])
    assert r.exit_code == 0, r.output
    rows = {(row["map"], row["item"]): row["value"] for row in json.loads(r.stdout)["rows"]}
    assert rows[("czs", "value at FRH 15 RRH 40")] == pytest.approx(float(_poly(15.0, 40.0)), rel=1e-7)  # kmh as 277.77778 mm/s
    # balance in % front, as everywhere else in ridecalc (the file holds the front fraction)
    assert rows[("balance", "value at FRH 15 RRH 40")] == pytest.approx(100 * (0.42 + 0.03 - 0.04), rel=1e-9)
    assert rows[("czs", "frh_max_mm")] == pytest.approx(30.0) and rows[("czs", "rrh_min_mm")] == pytest.approx(10.0)


@pytest.mark.parametrize("edit, says", [
    (lambda t: t, None),  # the file as written reads
    (lambda t: t.replace("[TEST_CONDITIONS]", "[CONDITIONS]"), "no [TEST_CONDITIONS] block"),
    (lambda t: t.replace("'mm'  'N'", "'furlong'  'N'"), "[UNITS] length 'furlong'"),
    (lambda t: t.replace("<kmh>  =  200", "<knots>  =  200"), "reference_velocity unit <knots>"),
    (lambda t: t.replace("reference_density  =  1.225", "reference_density  =  1225"), "reference_density 1225"),
    (lambda t: t.replace("[DRAG]", "[DRAG_FORCE]"), "no [DRAG] block"),
    (lambda t: t.replace("10\t4000\t4100", "10\t4000", 1), "[FRONT_DOWNFORCE] (XY_DATA) row has 2 cells"),
    (lambda t: t.replace("4100", "41OO", 1), "expected a number for [FRONT_DOWNFORCE] value"),
])
def test_a_broken_aer_file_is_named_with_what_was_expected(tmp_path, edit, says):
    tables = {"FRONT_DOWNFORCE": np.array([[4000.0, 4100.0], [3900.0, 4000.0]]),
              "REAR_DOWNFORCE": np.full((2, 2), 5000.0), "DRAG": np.full((2, 2), 2000.0)}
    text = _aer_text(np.array([10.0, 20.0]), np.array([30.0, 50.0]), tables)
    (tmp_path / "bad.aer").write_text(edit(text))
    r = runner.invoke(app, ["map", str(tmp_path / "bad.aer"), "--fit", "linear"])
    if says is None:
        assert r.exit_code == 0, r.output
        return
    assert r.exit_code == 2 and str(tmp_path / "bad.aer") in r.output and says in r.output, r.output
    assert "Traceback" not in r.output


# --- logger exports -------------------------------------------------------------------------
def _motec(path, channels, units, columns):
    """A MoTeC i2 CSV export: its metadata rows, two blank rows, the channel names, the units, two
    blank rows, then the samples, every cell quoted."""
    meta = ['"Format","MoTeC CSV File",,,"Workbook","test"', '"Venue","Sakhir",,,"Worksheet","Ride"',
            '"Vehicle","GP2-like"', '"Driver",""', '"Device","ADL3"', '"Comment",""',
            '"Log Date","13/12/2026",,,"Origin Time","0.000","s"', '"Sample Rate","100.000","Hz"',
            '"Duration","20.000","s"', '"Range","entire outing"', '"Beacon Markers",""', "", ""]
    rows = [",".join(f'"{c}"' for c in channels), ",".join(f'"{u}"' for u in units), "", ""]
    rows += [",".join(f'"{v:.6f}"' for v in r) for r in zip(*columns)]
    path.write_text("\n".join(meta + rows) + "\n")
    return path


def _aim(path, channels, units, columns):
    """An AiM Race Studio CSV export: metadata rows, a blank row, the channel names, the units, a
    blank row, then the samples."""
    meta = ['"Format","AiM CSV File"', '"Session","Test"', '"Vehicle","GP2-like"', '"Racer",""',
            '"Championship",""', '"Comment",""', '"Date","Sunday, December 13, 2026"', '"Time","17:00"',
            '"Sample Rate","20"', '"Duration","20.000"', '"Segment","Outing"', '"Beacon Markers",""',
            '"Segment Times",""', ""]
    rows = [",".join(f'"{c}"' for c in channels), ",".join(f'"{u}"' for u in units), ""]
    rows += [",".join(f"{v:.6f}" for v in r) for r in zip(*columns)]
    path.write_text("\n".join(meta + rows) + "\n")
    return path


def _log_setup(tmp_path, log, **channels) -> "object":
    keys = ", ".join(f"{k}: {v}" for k, v in channels.items())
    (tmp_path / "s.yaml").write_text(f"car: {CONFIGS / 'setup1_baseline.yaml'}\n"
                                     f"manoeuvre: {{type: log, file: {log.name}, {keys}}}\n")
    return tmp_path / "s.yaml"


def _qs_heights(sp_kph):
    sp = np.arange(0.0, 301.0, 5.0)
    _, res = runs.solve([load_setup(CONFIGS / "setup1_baseline.yaml")], sp)
    return (np.interp(sp_kph, sp, res["frh"][0] * 1e3), np.interp(sp_kph, sp, res["rrh"][0] * 1e3))


def test_solve_against_a_motec_log_gives_the_offsets_written_into_it(tmp_path):
    """A MoTeC log whose ride heights are the model's + 1.0 mm (front) and - 0.5 mm (rear), speed
    in mph and rear ride height in metres: the comparison finds -1.0 and +0.5 mm in every bin."""
    t = np.arange(0.0, 20.0, 0.01)
    kph = 101 + 7.4 * t
    f, r = _qs_heights(kph)
    log = _motec(tmp_path / "run.csv", ["Time", "Ground Speed", "Ride Height Front", "Ride Height Rear"],
                 ["s", "mph", "mm", "m"], [t, kph / 1.609344, f + 1.0, (r - 0.5) / 1000])
    setup = _log_setup(tmp_path, log, speed='"Ground Speed"', frh='"Ride Height Front"', rrh='"Ride Height Rear"')
    res = runner.invoke(app, ["solve", str(setup), "--speeds", "90:260:5", "-f", "json"])
    assert res.exit_code == 0, res.output
    vs = json.loads(res.stdout)["summary"]["vs_log"]
    assert vs["summary"]["log_format"] == "MoTeC" and vs["summary"]["samples"] == t.size
    assert vs["summary"]["mean_frh_mm"] == pytest.approx(-1.0, abs=2e-3)
    assert vs["summary"]["mean_rrh_mm"] == pytest.approx(0.5, abs=2e-3)
    assert vs["summary"]["rms_frh_mm"] == pytest.approx(1.0, abs=2e-3)
    assert [row["speed_kph"] for row in vs["rows"]] == [110, 130, 150, 170, 190, 210, 230, 250]
    assert all(row["diff_frh_mm"] == pytest.approx(-1.0, abs=5e-3) for row in vs["rows"])
    res = runner.invoke(app, ["solve", str(setup), "--speeds", "90:260:5"])
    assert "FRH: model - log -1.00 mm on average, RMS 1.00 mm over 2000 samples" in res.stdout


def test_simulate_against_its_own_trace_as_an_aim_log_versus_distance(tmp_path):
    """The time-domain trace written by simulate -o, re-exported as an AiM log versus distance
    (speed in m/s): the log's speed drives the same run, and the model meets its own ride heights
    (the distance-to-time step and the interpolation between samples are all that differ)."""
    base = CONFIGS / "setup1_baseline.yaml"
    (tmp_path / "b.yaml").write_text(f"car: {base}\nmanoeuvre: {{type: ramp, from_kph: 150, to_kph: 250, "
                                     "duration_s: 6}\nroad: {roughness: null}\n")
    out = tmp_path / "trace.csv"
    assert runner.invoke(app, ["simulate", str(tmp_path / "b.yaml"), "-o", str(out)]).exit_code == 0
    tr = np.genfromtxt(out, delimiter=",", names=True)
    tr = tr[::20]  # 100 Hz
    v = tr["speed_kph"] / 3.6
    dist = np.concatenate([[0.0], np.cumsum(np.diff(tr["time_s"]) * 0.5 * (v[1:] + v[:-1]))])
    log = _aim(tmp_path / "aim.csv", ["Distance", "GPS Speed", "RH F", "RH R"], ["m", "m/s", "mm", "mm"],
               [dist, v, tr["frh_mm"], tr["rrh_mm"]])
    (tmp_path / "s.yaml").write_text(f"car: {tmp_path / 'b.yaml'}\nmanoeuvre: {{type: log, file: {log}, "
                                     "speed: GPS Speed, frh: RH F, rrh: RH R}\n")
    res = runner.invoke(app, ["simulate", str(tmp_path / "s.yaml"), "-f", "json"])
    assert res.exit_code == 0, res.output
    vs = json.loads(res.stdout)["summary"]["vs_log"]["summary"]
    assert vs["log_format"] == "AiM"
    assert vs["rms_frh_mm"] < 0.02 and vs["rms_rrh_mm"] < 0.02


@pytest.mark.parametrize("channels, says", [
    ({"speed": "Speed"}, "no channel 'Speed' (for speed); the channels are 'Time', 'Ground Speed', 'Ride Height Front'"),
    ({"speed": "Ground Speed", "frh": "RHF"}, "no channel 'RHF' (for front ride height)"),
    ({"speed": "Ride Height Front"}, "channel 'Ride Height Front' (speed) is in 'mm'; expected one of km/h"),
])
def test_a_log_channel_that_is_not_there_is_named_with_the_channels_found(tmp_path, channels, says):
    t = np.arange(0.0, 2.0, 0.1)
    log = _motec(tmp_path / "run.csv", ["Time", "Ground Speed", "Ride Height Front"], ["s", "km/h", "mm"],
                 [t, 100 + t, 10 + 0 * t])
    setup = _log_setup(tmp_path, log, **{k: f'"{v}"' for k, v in channels.items()})
    r = runner.invoke(app, ["solve", str(setup)])
    assert r.exit_code == 2 and str(log) in r.output and says in r.output, r.output
    assert "Traceback" not in r.output


def test_a_log_manoeuvre_needs_its_file_and_speed_channel(tmp_path):
    (tmp_path / "s.yaml").write_text(f"car: {CONFIGS / 'setup1_baseline.yaml'}\nmanoeuvre: {{type: log, file: x.csv}}\n")
    r = runner.invoke(app, ["check", str(tmp_path / "s.yaml")])
    assert r.exit_code == 2 and "manoeuvre" in r.output and "needs speed" in r.output, r.output


def test_a_log_the_model_does_not_overlap_is_named(tmp_path):
    t = np.arange(0.0, 2.0, 0.1)
    log = _motec(tmp_path / "run.csv", ["Time", "Ground Speed", "Ride Height Front"], ["s", "km/h", "mm"],
                 [t, 100 + t, 10 + 0 * t])
    setup = _log_setup(tmp_path, log, speed='"Ground Speed"', frh='"Ride Height Front"')
    r = runner.invoke(app, ["solve", str(setup), "--speeds", "200:250:10"])
    assert r.exit_code == 2 and str(log) in r.output and "no logged sample" in r.output, r.output
    r = runner.invoke(app, ["solve", str(setup), "--speeds", "90:110:5"])
    assert r.exit_code == 0 and "RMS" in r.stdout, r.output


def test_the_logged_ride_heights_are_drawn_over_the_model(tmp_path):
    t = np.arange(0.0, 10.0, 0.05)
    kph = 150 + 10 * t
    f, r = _qs_heights(kph)
    log = _motec(tmp_path / "run.csv", ["Time", "Ground Speed", "RHF", "RHR"], ["s", "km/h", "mm", "mm"],
                 [t, kph, f + 0.5, r])
    setup = _log_setup(tmp_path, log, speed='"Ground Speed"', frh="RHF", rrh="RHR")
    for cmd in (["solve", str(setup), "--speeds", "140:260:10"], ["simulate", str(setup), "--duration", "2"]):
        out = tmp_path / f"{cmd[0]}.png"
        res = runner.invoke(app, cmd + ["--plot", str(out)])
        assert res.exit_code == 0, res.output
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_map_of_a_run_list_names_its_columns_and_hints_when_it_is_not_named(tmp_path):
    """The public F1 scan is a run list (one run per row, ride heights in m): plain `map` says how
    to read it; `--columns` reads it as a setup's run list would."""
    scan = ROOT / "aero_maps" / "canopy_f1_rh_scan.csv"
    r = runner.invoke(app, ["map", str(scan)])
    assert r.exit_code == 2 and "--columns frh=COL,rrh=COL" in r.stderr
    r = runner.invoke(app, ["map", str(scan), "--columns", "frh=hRideF,rrh=hRideR,front=CLiftBodyF",
                            "--ride-height-unit", "m", "--at", "5,80", "-f", "json"])
    assert r.exit_code == 0, r.output
    rows = {(row["map"], row["item"]): row["value"] for row in json.loads(r.stdout)["rows"]}
    from ridecalc.input.mapfile import read_run_list

    frh, rrh, vals = read_run_list(scan, {"frh": "hRideF", "rrh": "hRideR", "front": "CLiftBodyF"}, "m")
    assert rows[("front", "points")] == frh.size and rows[("front", "frh_min_mm")] == pytest.approx(frh.min())
    # metres read as millimetres: the scan's ride heights span 0.05 "mm"
    r = runner.invoke(app, ["map", str(scan), "--columns", "frh=hRideF,rrh=hRideR,front=CLiftBodyF"])
    assert r.exit_code == 2 and "--ride-height-unit m" in r.stderr
    for bad in (["--columns", "frh=hRideF,front=CLiftBodyF"], ["--columns", "frh=a,rrh=b"],
                ["--ride-height-unit", "m"], ["--columns", "frh=hRideF,rrh=hRideR,x=nope"]):
        r = runner.invoke(app, ["map", str(scan), *bad])
        assert r.exit_code == 2 and "Traceback" not in r.output, (bad, r.output)
