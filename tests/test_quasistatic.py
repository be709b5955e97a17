"""Quasi-static solver against closed forms and against scipy's fsolve."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, fsolve

from ridecalc.analysis import aeromaps
from ridecalc.analysis import quasistatic as qs
from ridecalc.input.config import load_setup
from ridecalc.physics import car as carmod
from ridecalc.physics.elements import G, bump_force

SPEEDS = np.array([0.0, 80.0, 150.0, 220.0, 300.0])


def _hand_ride_heights(s, v_kph, czs=1.5, bal=0.40, t2=0.0, t7=0.0):
    """Linear springs + Eq. 15 tyre + constant aero, by hand, per axle [mm]."""
    v = v_kph / 3.6
    q = 0.5 * 1.2 * v ** 2
    m = s.mass
    w = m.total_kg * G
    out = []
    for share, aero_share, unit, tyre in ((m.front_axle_share, bal, s.suspension.front, s.tyres.front),
                                          (1 - m.front_axle_share, 1 - bal, s.suspension.rear, s.tyres.rear)):
        extra = q * czs * aero_share / 2  # per wheel
        k_wheel = unit.spring_n_per_mm / unit.motion_ratio ** 2  # N/mm
        kt0 = tyre.t[3]
        f0 = w * share / 2
        drop_susp = extra / k_wheel
        drop_tyre = (f0 + extra) / (kt0 + t2 * v ** 2) + t7 * v ** 2 - f0 / kt0
        out.append(drop_susp + drop_tyre)
    return 20.0 - out[0], 40.0 - out[1]


@pytest.mark.parametrize("mr", [1.0, 1.5])
def test_linear_car_matches_hand_calculation(simple_car, mr):
    s = load_setup(simple_car(mrf=mr, mrr=mr, kf=150 * mr ** 2, kr=120 * mr ** 2))
    res = qs.solve(aeromaps.batch([s]), SPEEDS)
    frh, rrh = _hand_ride_heights(s, SPEEDS)
    assert res.converged.all()
    np.testing.assert_allclose(res["frh"][0] * 1e3, frh, atol=1e-6)
    np.testing.assert_allclose(res["rrh"][0] * 1e3, rrh, atol=1e-6)
    # and the balance is the map's, the efficiency CzS/CdS
    assert np.allclose(res.balance_front[0, 1:], 0.40)


def test_speed_dependent_tyre_matches_hand_calculation(simple_car):
    s = load_setup(simple_car(t2=0.0125, t7=-2.2e-4))
    res = qs.solve(aeromaps.batch([s]), SPEEDS)
    frh, rrh = _hand_ride_heights(s, SPEEDS, t2=0.0125, t7=-2.2e-4)
    np.testing.assert_allclose(res["frh"][0] * 1e3, frh, atol=1e-6)
    np.testing.assert_allclose(res["rrh"][0] * 1e3, rrh, atol=1e-6)


def test_preload_holds_the_car_until_the_load_exceeds_it(simple_car):
    # static spring force front: (600 g 0.45 / 2 - 15 g) = 1177 N; preload 2000 N holds it
    s = load_setup(simple_car(pf=2000.0, kf=100.0))
    speeds = np.arange(0, 301, 10.0)
    res = qs.solve(aeromaps.batch([s]), speeds)
    travel_mm = (res["w_f"][0] - res["w_f"][0, 0]) * 1e3
    q = 0.5 * 1.2 * (speeds / 3.6) ** 2
    load = 600 * G * 0.45 / 2 - 15 * G + q * 1.5 * 0.40 / 2
    held = load < 2000.0
    assert held.any() and (~held).any()
    # held: only the droop stop's 1e4 N/mm gives (<= 0.3 mm); beyond: the closed form P + K D = F
    assert np.all(np.abs(travel_mm[held]) < 0.3)
    d_expected = (load[~held] - 2000.0) / 100.0
    np.testing.assert_allclose(res["w_f"][0][~held] * 1e3, d_expected, atol=1e-6)


def test_negative_bump_gap_is_engaged_at_static(simple_car):
    bump = ", bump_stop: {gap_mm: -1.0, coefficients: [50, 20, 0, 0]}"
    s = load_setup(simple_car(bumpf=bump))
    b = aeromaps.batch([s])
    res = qs.solve(b, SPEEDS)
    e = (50e3, 20e6, 0.0, 0.0)
    f_static = 600 * G * 0.45 / 2 - 15 * G
    d_static = (f_static - bump_force(1e-3, *e)[0]) / 100e3
    assert b.col("w_static", 0)[0] == pytest.approx(d_static, abs=1e-12)
    d_contact = d_static - 1e-3
    for k, v in enumerate(SPEEDS):
        load = f_static + 0.5 * 1.2 * (v / 3.6) ** 2 * 1.5 * 0.4 / 2
        d = brentq(lambda x: 100e3 * x + bump_force(x - d_contact, *e)[0] - load, 0, 0.2, xtol=1e-15)
        assert res["w_f"][0, k] == pytest.approx(d, abs=1e-9)
    assert res.bump_engaged[0, :, 0].all()


def _independent_residual(b, s, v):
    """Unknowns FRH, RRH [m]: aero -> wheel loads -> travel by root finding -> ride heights."""
    from ridecalc.physics.forces import wheel_force

    maps = b.maps
    rho = s.conditions.air_density_kg_m3
    q = 0.5 * rho * v ** 2
    ref = (s.static_ride_height_mm.front * 1e-3, s.static_ride_height_mm.rear * 1e-3)
    inv_a = 1.0 / s.aero.decay.exponent if s.aero.decay else 0.0

    def decay(rh, r):
        if inv_a == 0 or rh >= r:
            return 1.0
        return max(rh / r, 0.0) ** inv_a

    def res(x):
        frh, rrh = x
        cz = float(maps.czs(frh * 1e3, rrh * 1e3))
        ab = float(maps.balance(frh * 1e3, rrh * 1e3))
        aero = (q * cz * ab * decay(frh, ref[0]), q * cz * (1 - ab) * decay(rrh, ref[1]))
        out = []
        for ax, rh in enumerate((frh, rrh)):
            c = b.corner[0, ax]
            load = c["f_static"] + aero[ax] / 2
            w = brentq(lambda w: wheel_force(c, b.dtab[0, ax], w)[0] - load, -0.01, 0.2, xtol=1e-15)
            kt = c["tyre"]["k0"] + c["tyre"]["t2"] * v * v
            dr = (load + c["m_unsprung"] * G) / kt + c["tyre"]["t7"] * v * v
            rh_model = c["rh_static"] - (w - c["w_static"]) - (dr - c["dr_static"])
            out.append(rh - rh_model)
        return out

    return res


@pytest.mark.parametrize("name", ["setup1_baseline.yaml", "setup2_porpoising.yaml"])
def test_bundled_car_agrees_with_fsolve(name):
    s = load_setup(CONFIGS / name)
    b = aeromaps.batch([s])
    speeds = np.arange(0, 291, 10.0)
    res = qs.solve(b, speeds)
    assert res.converged.all()
    x = np.array([s.static_ride_height_mm.front, s.static_ride_height_mm.rear]) * 1e-3
    for k, v in enumerate(speeds):
        x = fsolve(_independent_residual(b, s, v / 3.6), x, xtol=1e-13)
        assert abs(x[0] - res["frh"][0, k]) * 1e3 < 1e-4
        assert abs(x[1] - res["rrh"][0, k]) * 1e3 < 1e-4


def test_bundled_baseline_falls_and_moves_balance_forward():
    s = load_setup(CONFIGS / "setup1_baseline.yaml")
    res = qs.solve(aeromaps.batch([s]), np.arange(0, 291, 10.0))
    assert np.all(np.diff(res["frh"][0]) < 0) and np.all(np.diff(res["rrh"][0]) < 0)
    assert np.all(np.diff(res.balance_front[0, 1:]) > 0)


def test_batch_equals_single_setups():
    s1 = load_setup(CONFIGS / "setup1_baseline.yaml")
    s3 = carmod.with_static_heights(s1, 19.0, 45.0)
    both = qs.solve(aeromaps.batch([s1, s3]), SPEEDS)
    alone = qs.solve(aeromaps.batch([s3]), SPEEDS)
    np.testing.assert_array_equal(both.raw[1], alone.raw[0])


def test_plank_contact_is_flagged(simple_car):
    s = load_setup(simple_car(czs=12.0, kf=20.0, kr=20.0))
    res = qs.solve(aeromaps.batch([s]), np.arange(0, 301, 20.0))
    assert res.converged.all()
    assert res.plank_contact[0].any()
    assert res["plank_f"][0][res["frh"][0] < 0].min() > 0




@settings(max_examples=20, deadline=None)
@given(kf=st.floats(60, 400), kr=st.floats(60, 400), mr=st.floats(1.0, 2.0), ktf=st.floats(150, 400),
       ktr=st.floats(150, 400), czs=st.floats(0.2, 1.2), bal=st.floats(0.3, 0.6))
def test_any_linear_car_matches_the_hand_calculation(tmp_path_factory, kf, kr, mr, ktf, ktr, czs, bal):
    import conftest

    folder = tmp_path_factory.mktemp("car")
    frh = np.arange(0, 41, 5.0)
    rrh = np.arange(0, 81, 10.0)
    ones = np.ones((frh.size, rrh.size))
    for name, val in (("czs.csv", czs), ("cds.csv", 1.0), ("bal.csv", bal)):
        conftest.write_grid(folder / name, frh, rrh, val * ones)
    text = conftest.SIMPLE_CAR.format(fit="polynomial", kf=kf * mr ** 2, kr=kr * mr ** 2, mrf=mr, mrr=mr, pf=0,
                                      pr=0, ktf=ktf, ktr=ktr, t2=0.0, t7=0.0, bumpf="")
    (folder / "car.yaml").write_text(text)
    s = load_setup(folder / "car.yaml")
    speeds = np.array([0.0, 120.0, 240.0])
    res = qs.solve(aeromaps.batch([s]), speeds)
    frh_hand, rrh_hand = _hand_ride_heights(s, speeds, czs=czs, bal=bal)
    ok = (frh_hand > 0) & (rrh_hand > 0)          # off the plank: the hand formula holds
    np.testing.assert_allclose(res["frh"][0][ok] * 1e3, frh_hand[ok], atol=1e-6)
    np.testing.assert_allclose(res["rrh"][0][ok] * 1e3, rrh_hand[ok], atol=1e-6)
