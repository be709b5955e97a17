"""Results are never silently wrong (#23): a verdict covers the car's whole speed range, a unit
slip is caught before any result, names mean one thing."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS

import ridecalc
from ridecalc import api
from ridecalc.input.config import RAMP_KPH_PER_S, load_setup

CAR = CONFIGS / "gp2_car.yaml"
PORPOISING = "aero: {decay: {exponent: 7, reference: static}, unsteady: {time_constant_s: 0.03}}\n"


def _setup(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    statics = "" if "static_ride_height_mm" in text else "static_ride_height_mm: {front: 14.0, rear: 35.0}\n"
    path.write_text(f"car: {CAR}\n{statics}" + text)
    return load_setup(path)


# --- coverage --------------------------------------------------------------------------------------
def test_the_default_ramp_reaches_the_top_speed_plus_the_margin(tmp_path):
    s = _setup(tmp_path, "top_speed_kph: 330\n")
    m = s.manoeuvre
    assert m.type == "ramp" and m.to_kph == 340 and m.from_kph == 150
    assert m.duration_s == pytest.approx((340 - 150) / RAMP_KPH_PER_S)
    bundled = load_setup(CONFIGS / "quarter_dynamic.yaml")  # 290 kph: the ramp it always had
    assert bundled.manoeuvre.to_kph == bundled.top_speed_kph + 10 or "manoeuvre" in bundled.model_fields_set


def test_a_run_short_of_the_top_speed_says_so(tmp_path):
    s = _setup(tmp_path, "top_speed_kph: 330\nspeeds_kph: [0, 290, 10]\n"
               "manoeuvre: {type: ramp, from_kph: 150, to_kph: 300, duration_s: 20}\n")
    st = api.stability(s)
    assert any("290-330 kph" in w for w in st.report.warnings)
    assert "analysed 0-290 kph (linear stability)" in st.notes
    sim = api.simulate(s, seeds=1)
    assert any("300-330 kph" in w for w in sim.report.warnings)
    assert any(n.startswith("analysed 150-300 kph") for n in sim.notes)
    full = api.simulate(_setup(tmp_path, "top_speed_kph: 330\n", "f.yaml"), seeds=1)
    assert not full.report.warnings and any(n.startswith("analysed 150-340 kph") for n in full.notes)


def test_the_sweep_counts_no_point_clear_beyond_what_it_analysed(tmp_path):
    short = _setup(tmp_path, "top_speed_kph: 330\nmanoeuvre: {type: ramp, from_kph: 150, to_kph: 300, "
                   "duration_s: 20}\n")
    r = api.sweep(short, front_mm=(0, 2, 2), rear_mm=(0, 4, 4), seeds=1)
    assert r.data.td_max_kph == pytest.approx(300)
    assert r.data.best == -1 and not r.data.eligible.any()
    assert r.report.warnings and "340 kph" in r.report.warnings[0]
    assert any("time domain was not run up to 340" in n for n in r.notes)
    default = _setup(tmp_path, "top_speed_kph: 330\n", "d.yaml")  # the default ramp is extended for the rule
    r = api.sweep(default, front_mm=(0, 2, 2), rear_mm=(0, 4, 4), seeds=1, margin_kph=20)
    assert r.data.td_max_kph == pytest.approx(350, abs=0.1) and not r.report.warnings
    assert any(n.startswith("analysed 0-") and "time domain up to 350 kph" in n for n in r.notes)


# --- plausibility before any result ----------------------------------------------------------------
def test_a_map_in_metres_read_as_millimetres_is_refused(tmp_path, capsys):
    from ridecalc import cli

    text = (CONFIGS / "setup_f1_scan.yaml").read_text().replace("ride_height_unit: m", "")
    text = text.replace("car: gp2_car.yaml", f"car: {CAR}").replace("../aero_maps", str(CONFIGS.parent / "aero_maps"))
    (tmp_path / "f1.yaml").write_text(text)
    for command in ("check", "solve", "stability"):
        code = cli.main([command, str(tmp_path / "f1.yaml")])
        out, err = capsys.readouterr()
        assert code == 2 and out == "" and "ride_height_unit: m" in err and "aero.axles" in err, err


def test_static_heights_far_outside_the_map_are_refused(tmp_path):
    from ridecalc.errors import InputError

    s = _setup(tmp_path, "static_ride_height_mm: {front: 60.0, rear: 35.0}\n")  # the map spans FRH 0-25 mm
    with pytest.raises(InputError, match="static FRH 60 mm lies 35 mm outside"):
        api.solve(s, [0])
    near = _setup(tmp_path, "static_ride_height_mm: {front: 30.0, rear: 35.0}\n", "n.yaml")  # 5 mm out: a car
    assert api.solve(near, [0]).frh_mm[0] == pytest.approx(30.0)


def test_a_row_with_aero_no_car_has_stops_the_solve(simple_car, tmp_path, capsys):
    from conftest import write_grid

    from ridecalc import cli

    path = simple_car()
    frh, rrh = np.arange(10, 41, 5.0), np.arange(0, 81, 10.0)
    write_grid(tmp_path / "cds.csv", frh, rrh, (0.1 + 0.2 * (frh - 10))[:, None] * np.ones(rrh.size))
    for q in ("czs", "bal"):  # the same domain for every map
        v = {"czs": 1.5, "bal": 0.4}[q]
        write_grid(tmp_path / f"{q}.csv", frh, rrh, v * np.ones((frh.size, rrh.size)))
    r = api.solve(load_setup(path), list(range(0, 300, 10)), partial=True)
    assert r.failure and "outside the aero map" in r.failure and "drag -" in r.failure
    assert (r.drag_n >= 0).all() and r.drag_n.max() > 0  # no printed row holds the negative drag
    code = cli.main(["solve", str(path), "-f", "csv"])
    out, err = capsys.readouterr()
    assert code == 3 and "the solve stops at" in err
    drag = [float(line.split(",")[7]) for line in out.strip().splitlines()[1:]]
    assert drag and min(drag) >= 0 and len(drag) == r.drag_n.size
