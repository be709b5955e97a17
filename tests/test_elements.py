"""Element laws and the options that exercise them through the whole solver."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from hypothesis import given
from hypothesis import strategies as st

from ridecalc.analysis import aeromaps, runs
from ridecalc.analysis import quasistatic as qs
from ridecalc.input.config import load_setup
from ridecalc.physics.elements import (
    G,
    MotionRatio,
    bump_force,
    damper_force,
    motion_ratio_map,
    spring_unit_force,
    third_element_force,
)


def test_bump_stop_polynomial_and_rate():
    e = (500e3, 1000e6, 100e9, 0.0)  # 500 N/mm, 1000 N/mm^2, 100 N/mm^3
    f, k = bump_force(0.002, *e)
    assert f == pytest.approx(500 * 2 + 1000 * 4 + 100 * 8)
    assert k == pytest.approx((500 + 2 * 1000 * 2 + 3 * 100 * 4) * 1e3)
    assert bump_force(-0.001, *e) == (0.0, 0.0)


def test_spring_unit_preload_and_droop_stop():
    f, k = spring_unit_force(0.001, 450.0, 700e3, 1.0, 0, 0, 0, 0, 1e7)
    assert f == pytest.approx(450 + 700) and k == 700e3
    f, k = spring_unit_force(-1e-5, 450.0, 700e3, 1.0, 0, 0, 0, 0, 1e7)
    assert f == pytest.approx(450 - 100) and k == 1e7


def test_damper_slopes_knee_and_multiplier():
    args = (8e3, 12e3, 0.05, 2e3, 3e3, 2.0)
    assert damper_force(0.02, *args) == pytest.approx(2 * 8e3 * 0.02)
    assert damper_force(0.10, *args) == pytest.approx(2 * (8e3 * 0.05 + 2e3 * 0.05))
    assert damper_force(-0.10, *args) == pytest.approx(2 * (-12e3 * 0.05 - 3e3 * 0.05))


def test_motion_ratio_table_integrates_dw_over_mr():
    mr = MotionRatio(((0.0, 1.5), (20.0, 2.0)))
    tab = mr.deflection_table()
    for w_mm in (10.0, 10.1, 3.3):  # a grid node and two points between nodes
        d, s, _ = motion_ratio_map(w_mm * 1e-3, tab)
        # integral of dw / (1.5 + 0.025 w_mm) from 0 to w
        exact = np.log((1.5 + 0.025 * w_mm) / 1.5) / 0.025 * 1e-3
        assert d == pytest.approx(exact, rel=1e-8)
        assert 1 / s == pytest.approx(1.5 + 0.025 * w_mm, rel=1e-6)


def test_motion_ratio_map_is_smooth_and_consistent():
    """D(W) is C1 with a continuous slope across grid nodes (no steps for Newton to cycle on),
    and the returned slope and curvature are the derivatives of D."""
    tab = MotionRatio(((0.0, 1.8), (10.0, 1.5), (30.0, 1.6))).deflection_table()
    node = 0.005  # a grid node
    below = motion_ratio_map(node - 1e-12, tab)
    above = motion_ratio_map(node + 1e-12, tab)
    assert below[1] == pytest.approx(above[1], rel=1e-9)
    for w in (0.0012, 0.0101, 0.0237):
        d, s, c = motion_ratio_map(w, tab)
        h = 1e-7
        assert s == pytest.approx((motion_ratio_map(w + h, tab)[0] - motion_ratio_map(w - h, tab)[0]) / (2 * h),
                                  rel=1e-6)
        assert c == pytest.approx((motion_ratio_map(w + h, tab)[1] - motion_ratio_map(w - h, tab)[1]) / (2 * h),
                                  rel=1e-4, abs=1e-3)
    const = MotionRatio.constant(1.6).deflection_table()
    d, s, c = motion_ratio_map(0.0123, const)
    assert d == pytest.approx(0.0123 / 1.6, rel=1e-12) and s == pytest.approx(1 / 1.6, rel=1e-12)
    assert abs(c) < 1e-6


def test_third_element_closed_form(simple_car):
    extra = ""
    path = simple_car()
    text = path.read_text().replace("gas_preload_n: 0.0}", "gas_preload_n: 0.0, third_element: "
                                    "{spring_n_per_mm: 60, motion_ratio: 1.0, gap_mm: 2.0}}", 1)
    path.write_text(text + extra)
    s = load_setup(path)
    speeds = np.arange(0, 301, 25.0)
    res = qs.solve(aeromaps.batch([s]), speeds)
    dfw = 0.5 * 1.2 * (speeds / 3.6) ** 2 * 1.5 * 0.40 / 2            # per front wheel [N]
    kw, k3, gap = 100.0, 60.0, 2.0                                     # N/mm, N/mm, mm
    dw = np.where(dfw / kw <= gap, dfw / kw, (dfw + 0.5 * k3 * gap) / (kw + 0.5 * k3))
    np.testing.assert_allclose((res["w_f"][0] - res["w_f"][0, 0]) * 1e3, dw, atol=1e-6)
    assert (dw > gap).any() and (dw < gap).any()
    assert third_element_force(0.0, 1.0, 0.0, 60e3, 0.001, 1.0, 0, 0, 0, 0, 1e7) == (0.0, 0.0)


def test_third_element_engaged_at_static(simple_car):
    path = simple_car()
    text = path.read_text().replace("gas_preload_n: 0.0}", "gas_preload_n: 0.0, third_element: "
                                    "{spring_n_per_mm: 60, motion_ratio: 1.0, gap_mm: -1.0}}", 1)
    path.write_text(text)
    s = load_setup(path)
    b = aeromaps.batch([s])
    from ridecalc.physics.forces import wheel_force

    # at static the wheel carries its static load, the third element 60 N/mm x 1 mm of it
    fw, _, _, _ = wheel_force(b.corner[0, 0], b.dtab[0, 0], b.col("w_static", 0)[0])
    assert fw == pytest.approx(b.col("f_static", 0)[0], rel=1e-12)
    f_static = 600 * G * 0.45 / 2 - 15 * G
    assert b.col("w_static", 0)[0] == pytest.approx((f_static - 0.5 * 60.0) / 100e3, rel=1e-9)
    speeds = np.arange(0, 301, 50.0)
    res = qs.solve(b, speeds)
    dfw = 0.5 * 1.2 * (speeds / 3.6) ** 2 * 1.5 * 0.40 / 2
    np.testing.assert_allclose((res["w_f"][0] - res["w_f"][0, 0]) * 1e3, dfw / (100 + 30), atol=1e-6)


def test_decay_reference_in_mm(tmp_path):
    p = tmp_path / "ref.yaml"
    p.write_text(f"car: {CONFIGS / 'gp2_car.yaml'}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\n"
                 "aero: {decay: {exponent: 7, reference: {front_mm: 30, rear_mm: 60}}}\n")
    s = load_setup(p)
    b = aeromaps.batch([s])
    res = qs.solve(b, [0.0, 200.0])
    q = 0.5 * 1.2 * (200 / 3.6) ** 2
    frh, rrh = res["frh"][0, 1] * 1e3, res["rrh"][0, 1] * 1e3
    cz, ab = float(b.maps.czs(frh, rrh)), float(b.maps.balance(frh, rrh))
    assert res["aero_f"][0, 1] == pytest.approx(q * cz * ab * (frh / 30) ** (1 / 7), rel=1e-9)
    assert res["aero_r"][0, 1] == pytest.approx(q * cz * (1 - ab) * (rrh / 60) ** (1 / 7), rel=1e-9)


@pytest.mark.parametrize("fit", ["cubic", "linear"])
def test_interpolated_maps_through_the_solver(tmp_path, fit):
    p = tmp_path / "fit.yaml"
    p.write_text(f"car: {CONFIGS / 'gp2_car.yaml'}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\naero: {{fit: {fit}}}\n")
    s = load_setup(p)
    res = qs.solve(aeromaps.batch([s]), np.arange(0, 291, 10.0))
    poly = qs.solve(aeromaps.batch([load_setup(CONFIGS / "setup1_baseline.yaml")]), np.arange(0, 291, 10.0))
    assert res.converged.all()
    # another fit of the same map: the same car within a fraction of a millimetre
    assert np.abs(res["frh"] - poly["frh"]).max() < 0.3e-3


def test_convective_lag_time_constant(tmp_path):
    p = tmp_path / "conv.yaml"
    p.write_text(f"car: {CONFIGS / 'gp2_car.yaml'}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\n"
                 "aero: {decay: {exponent: 7}, unsteady: {convective_lengths: 1.0}}\n")
    s = load_setup(p)
    b = aeromaps.batch([s])
    from ridecalc.physics.dynamics import _lag_tau

    assert _lag_tau(b.body[0], 70.0) == pytest.approx(2.5 / 70.0)
    st, _ = runs.stability_of([s], np.arange(150, 291, 10.0))
    assert np.isfinite(st.zeta).any()


def test_static_divergence_of_a_strong_ground_effect(tmp_path):
    """Downforce rising steeply as the car drops beats the springs: a real root crosses zero."""
    (tmp_path / "floor.csv").write_text("rh_mm,czs_m2\n0,4.0\n20,3.0\n40,2.0\n60,1.0\n80,0.0\n")
    p = tmp_path / "q.yaml"
    p.write_text("model: quarter_car\nname: sucker\nmass: {sprung_kg: 150, unsprung_kg: 20}\n"
                 "suspension: {spring_n_per_mm: 40, damper: {bump_n_s_per_mm: 3, rebound_n_s_per_mm: 3}}\n"
                 "tyre: {vertical_stiffness_n_per_mm: 300}\n"
                 "aero: {upper_czs_m2: 0.0, floor: {file: floor.csv}}\nstatic_ride_height_mm: 60\n")
    s = load_setup(p)
    # between 100 and 110 kph the equilibrium snaps from 22 mm onto the plank
    st, res = runs.stability_of([s], np.arange(0, 251, 10.0))
    assert st.divergence_kph[0] == 110.0
    assert res.plank_contact[0, 11] and not res.plank_contact[0, 10]
    st, _ = runs.stability_of([s], np.arange(0, 101, 10.0))
    assert np.isnan(st.divergence_kph[0])


def test_drag_height_moves_load_to_the_rear(simple_car):
    base = load_setup(simple_car())
    high = load_setup(simple_car(extra=""))
    high = high.model_copy(update={"aero": high.aero.model_copy(update={"drag_height_m": 0.3})})
    v = 250.0
    r0 = qs.solve(aeromaps.batch([base]), [v])
    r1 = qs.solve(aeromaps.batch([high]), [v])
    fd = 0.5 * 1.2 * (v / 3.6) ** 2 * 1.0                       # CdS 1 m^2
    transfer = fd * 0.3 / 3.0 / 2                                # per wheel
    assert r0["tyre_f"][0, 0] - r1["tyre_f"][0, 0] == pytest.approx(transfer, rel=1e-9)
    assert r1["tyre_r"][0, 0] - r0["tyre_r"][0, 0] == pytest.approx(transfer, rel=1e-9)


def test_wing_delta_adds_to_the_map(simple_car):
    extra = "  wings: [{quantity: czs, angle_deg: 2.0, b: [0.01, 0.05, 0.0], c: 0.02}]\n"
    path = simple_car()
    text = path.read_text().replace("  fit: polynomial\n", "  fit: polynomial\n" + extra)
    path.write_text(text)
    s = load_setup(path)
    b = aeromaps.batch([s])
    assert float(b.maps.czs(10.0, 30.0)) == pytest.approx(1.5 + 0.04 + 0.10 + 0.02)


def test_road_profile_file_and_bump_at_distance(tmp_path):
    from ridecalc.physics import inputs

    (tmp_path / "road.csv").write_text("distance_m,height_mm\n0,0\n100,0\n101,10\n102,0\n500,0\n")
    p = tmp_path / "s.yaml"
    p.write_text(f"car: {CONFIGS / 'gp2_car.yaml'}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\n"
                 "manoeuvre: {type: constant, speed_kph: 180, duration_s: 4}\n"
                 "road: {file: road.csv, roughness: null, bumps: [{at_m: 150, height_mm: 4, length_m: 2}]}\n")
    s = load_setup(p)
    drv = inputs.drive(runs.speed_trace(s), runs.road_spec(s), s.wheelbase_m, 0.001, 4.0)
    v = 50.0
    i = np.argmin(np.abs(drv.t - 101 / v))
    assert drv.z_front[i] == pytest.approx(0.010, abs=1e-4)          # the profile's peak at 101 m
    j = np.argmin(np.abs(drv.t - (101 + s.wheelbase_m) / v))
    assert drv.z_rear[j] == pytest.approx(0.010, abs=1e-4)           # the rear meets it a wheelbase later
    k = np.argmin(np.abs(drv.t - 151 / v))
    assert drv.z_front[k] == pytest.approx(0.004, abs=1e-5)          # the raised cosine's crest
    out = runs.simulate([s])
    assert np.ptp(out.sim["frh"][0]) > 1e-3




@given(d=st.floats(-0.01, 0.08), h=st.floats(1e-7, 1e-3), gap=st.floats(-0.005, 0.02),
       e=st.lists(st.floats(0, 2000), min_size=4, max_size=4))
def test_spring_unit_is_monotone_and_its_rate_is_its_slope(d, h, gap, e):
    args = (450.0, 500e3, gap, e[0] * 1e3, e[1] * 1e6, e[2] * 1e9, e[3] * 1e12, 1e7)
    f0, k0 = spring_unit_force(d, *args)
    f1, _ = spring_unit_force(d + h, *args)
    assert f1 >= f0
    kinks = [0.0, gap]
    if all(abs(d - x) > 2e-6 for x in kinks):
        fp, _ = spring_unit_force(d + 1e-9, *args)
        fm, _ = spring_unit_force(d - 1e-9, *args)
        assert (fp - fm) / 2e-9 == pytest.approx(k0, rel=1e-4, abs=1.0)
