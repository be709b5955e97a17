"""Aero data as engineers have it: run lists in their own column names and units, front and rear
coefficients instead of a CzS map and a balance map."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc import runs
from ridecalc.cli import app
from ridecalc.config import load_setup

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
    _, ra, _ = runs.solve([load_setup(tmp_path / "a.yaml")], sp)
    _, rb, _ = runs.solve([load_setup(tmp_path / "b.yaml")], sp)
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
    _, res, _ = runs.solve([s], [0.0, 250.0])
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
    _, a, _ = runs.solve([load_setup(F1)], sp)
    _, b, _ = runs.solve([load_setup(p)], sp)
    np.testing.assert_allclose(a["aero_f"] + a["aero_r"], b["aero_f"] + b["aero_r"], rtol=1e-6)
    np.testing.assert_allclose(a.balance_front, b.balance_front, rtol=1e-6)
