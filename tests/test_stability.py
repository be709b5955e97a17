"""Linear stability against closed forms, and the bundled cases' verdicts (what the paper and the article show)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from reference_values import SETUP2_FREQ_HZ, SETUP2_ONSET_KPH, SETUP3_DELAY_KPH

from ridecalc.analysis import aeromaps, runs
from ridecalc.input.config import load_setup

QUARTER_NO_AERO = """\
name: plain quarter car
model: quarter_car
mass: {{sprung_kg: 250, unsprung_kg: 35}}
suspension: {{spring_n_per_mm: 30, damper: {{bump_n_s_per_mm: {cb}, rebound_n_s_per_mm: {cr}}}}}
tyre: {{vertical_stiffness_n_per_mm: 200}}
aero: {{upper_czs_m2: 0.0, floor: {{file: floor.csv}}}}
static_ride_height_mm: 60
"""


def _quarter(tmp_path, cb, cr):
    (tmp_path / "floor.csv").write_text("rh_mm,czs_m2\n0,0\n10,0\n20,0\n100,0\n")
    p = tmp_path / "q.yaml"
    p.write_text(QUARTER_NO_AERO.format(cb=cb, cr=cr))
    return load_setup(p)


def test_undamped_quarter_car_frequencies_by_hand(tmp_path):
    s = _quarter(tmp_path, 0, 0)
    st, _ = runs.stability_of([s], [0.0])
    ms, mu, ks, kt = 250.0, 35.0, 30e3, 200e3
    a, b = ks / ms + (ks + kt) / mu, ks * kt / (ms * mu)
    w2 = np.array([(a - np.sqrt(a * a - 4 * b)) / 2, (a + np.sqrt(a * a - 4 * b)) / 2])
    np.testing.assert_allclose(st.freq_hz[0, 0], np.sqrt(w2) / (2 * np.pi), rtol=1e-6)
    np.testing.assert_allclose(st.zeta[0, 0], 0.0, atol=1e-7)
    assert list(st.mode[0, 0]) == [0, 1]  # body, then wheel hop


def test_damped_quarter_car_from_its_characteristic_polynomial(tmp_path):
    # bump 2, rebound 4 N s/mm: the linear model uses the mean, 3 N s/mm
    s = _quarter(tmp_path, 2, 4)
    st, _ = runs.stability_of([s], [0.0])
    ms, mu, ks, kt, c = 250.0, 35.0, 30e3, 200e3, 3e3
    # det([ms s^2 + c s + ks, -(c s + ks)], [-(c s + ks), mu s^2 + c s + ks + kt]) = 0
    poly = np.polysub(np.polymul([ms, c, ks], [mu, c, ks + kt]), np.polymul([c, ks], [c, ks]))
    roots = np.roots(poly)
    roots = roots[roots.imag > 0]
    roots = roots[np.argsort(roots.imag)]
    np.testing.assert_allclose(st.freq_hz[0, 0], roots.imag / (2 * np.pi), rtol=1e-6)
    np.testing.assert_allclose(st.zeta[0, 0], -roots.real / np.abs(roots), rtol=1e-5)


def test_half_car_static_modes_match_the_linear_stiffness_matrix(tmp_path):
    p = tmp_path / "undamped.yaml"
    p.write_text(f"car: {CONFIGS / 'gp2_car.yaml'}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\n"
                 "suspension: {front: {damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}},\n"
                 "             rear: {damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}}}\n")
    s = load_setup(p)
    b = aeromaps.batch([s])
    st, _ = runs.stability_of([s], [0.0])
    # undamped check on the 4x4 mass/stiffness system at rest (no aero at 0 kph)
    a, bb = b.col("a")[0], b.col("b")[0]
    kf = 2 * 700e3 / 1.6 ** 2
    kr = 2 * 500e3 / 1.5 ** 2
    ktf, ktr = 2 * 320e3, 2 * 340e3
    K = np.array([[kf + kr, kf * a - kr * bb, -kf, -kr],
                  [kf * a - kr * bb, kf * a * a + kr * bb * bb, -kf * a, kr * bb],
                  [-kf, -kf * a, kf + ktf, 0], [-kr, kr * bb, 0, kr + ktr]])
    M = np.diag([b.col("m_sprung")[0], 900.0, 36.0, 44.0])
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    np.testing.assert_allclose(np.sort(st.freq_hz[0, 0]), w / (2 * np.pi), rtol=1e-6)
    np.testing.assert_allclose(st.zeta[0, 0], 0.0, atol=1e-7)


@pytest.fixture(scope="module")
def onsets():
    names = ["setup1_baseline", "setup2_porpoising", "setup3_raised_5_10", "setup4_raised_10_20",
             "setup2_damping_x2", "setup2_stiff_rear_bump"]
    setups = {n: load_setup(CONFIGS / f"{n}.yaml") for n in names}
    speeds = np.arange(0, 291, 5.0)
    out = {}
    for n, s in setups.items():
        st, res = runs.stability_of([s], speeds)
        out[n] = (st, res)
    return out


def test_paper_setup1_is_stable_to_top_speed(onsets):
    st, _ = onsets["setup1_baseline"]
    assert np.isnan(st.onset_kph[0]) and np.isnan(st.divergence_kph[0])


def test_paper_setup2_loses_damping_between_200_and_260_kph_at_5_to_10_hz(onsets):
    st, _ = onsets["setup2_porpoising"]
    assert SETUP2_ONSET_KPH[0] <= st.onset_kph[0] <= SETUP2_ONSET_KPH[1]
    assert SETUP2_FREQ_HZ[0] <= st.onset_hz[0] <= SETUP2_FREQ_HZ[1]


def test_raising_the_car_delays_then_removes_the_onset(onsets):
    on2 = onsets["setup2_porpoising"][0].onset_kph[0]
    on3 = onsets["setup3_raised_5_10"][0].onset_kph[0]
    assert np.isnan(on3) or on3 >= on2 + SETUP3_DELAY_KPH
    assert np.isnan(onsets["setup4_raised_10_20"][0].onset_kph[0])


def test_damping_x2_helps_less_than_setup3(onsets):
    on2 = onsets["setup2_porpoising"][0].onset_kph[0]
    ond = onsets["setup2_damping_x2"][0].onset_kph[0]
    on3 = onsets["setup3_raised_5_10"][0].onset_kph[0]
    assert ond > on2                                  # it helps ...
    assert np.isnan(on3) or on3 > ond                 # ... less than the ride-height change


def test_setup4_costs_downforce_against_setup1(onsets):
    k = 50  # 250 kph
    r1 = onsets["setup1_baseline"][1]
    r4 = onsets["setup4_raised_10_20"][1]
    assert r4["aero_f"][0, k] + r4["aero_r"][0, k] < r1["aero_f"][0, k] + r1["aero_r"][0, k]


def test_stiffer_rear_bump_stop_what_our_model_gives(onsets):
    """The paper saw PAPER_STIFF_BUMP_ONSET_KPH (210 -> 220 kph); our model brings the onset
    earlier (the README explains why from the modes)."""
    on2 = onsets["setup2_porpoising"][0].onset_kph[0]
    onb = onsets["setup2_stiff_rear_bump"][0].onset_kph[0]
    assert onb < on2
    # and the dynamic rear ride height at 250 kph is indeed higher with the stiffer bump stop
    assert onsets["setup2_stiff_rear_bump"][1]["rrh"][0, 50] > onsets["setup2_porpoising"][1]["rrh"][0, 50]


def test_each_column_is_one_mode_across_speeds():
    """Across the bump-stop contacts (197-210 kph) #2's hop modes cross in frequency; sorted by
    frequency their columns would swap. Named by energy, each column's frequency moves smoothly."""
    from conftest import CONFIGS

    from ridecalc.analysis import runs
    from ridecalc.input.config import load_setup

    st, _ = runs.stability_of([load_setup(CONFIGS / "setup2_porpoising.yaml")], np.arange(150.0, 300.0, 5.0))
    for name in ("heave", "pitch", "front hop", "rear hop"):
        f = st.freq_hz[0, :, st.names.index(name)]
        assert np.isfinite(f).all() and (np.diff(f) > -0.05).all(), name
    front, rear = (st.freq_hz[0, :, st.names.index(n)] for n in ("front hop", "rear hop"))
    assert (front[0] > rear[0]) and (front[-1] > rear[-1]) and (front < rear).any()  # they do cross


def test_eigenvalues_of_a_big_batch_on_two_threads_are_numpys():
    """Split over two threads from EIG_THREADS_FROM matrices: the same values and vectors, and
    the same dtype, also where one half has only real eigenvalues and the other complex ones."""
    from ridecalc.analysis import stability_analysis as sa

    rng = np.random.default_rng(5)
    k = sa.EIG_THREADS_FROM // 2 + 1  # two rows of k matrices are enough to be split
    sym = rng.standard_normal((2, k, 6, 6))
    jac = np.concatenate([sym + np.swapaxes(sym, 2, 3), rng.standard_normal((2, k, 6, 6))])  # real, then mixed
    for batch in (jac, jac[:2]):
        lam, vec = sa._eig(batch)
        ref_lam, ref_vec = np.linalg.eig(batch)
        assert lam.dtype == ref_lam.dtype and vec.dtype == ref_vec.dtype
        np.testing.assert_array_equal(lam, ref_lam)
        np.testing.assert_array_equal(vec, ref_vec)
