"""The paper's next step, begun: a heave damper on the third element's travel (#27)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS

import ridecalc
from ridecalc.analysis import aeromaps


def with_heave_damper(tmp_path, name, front):
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\nname: {name}\nsuspension:\n  front:\n{front}")
    return ridecalc.load_setup(p)


def test_a_heave_damper_is_the_corner_damper_it_replaces(tmp_path):
    """On a half car's axle the corners and the third element share one travel: a corner damper c
    at motion ratio MR (each wheel c/MR^2) is a heave damper 2 c mr^2 / MR^2 at the third
    element's ratio mr. Same modes at every speed, same time-domain run."""
    mr_corner, mr3 = 1.6, 1.2
    k = 2 * mr3 ** 2 / mr_corner ** 2
    corner = with_heave_damper(tmp_path, "corner", "    damper: {bump_n_s_per_mm: 8, rebound_n_s_per_mm: 12}\n")
    heave = with_heave_damper(tmp_path, "heave", "    damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}\n"
                              f"    third_element: {{spring_n_per_mm: 0, motion_ratio: {mr3}, damper: "
                              f"{{bump_n_s_per_mm: {8 * k}, rebound_n_s_per_mm: {12 * k}}}}}\n")
    a, b = ridecalc.stability(corner), ridecalc.stability(heave)
    for col in ("heave_hz", "heave_zeta", "pitch_hz", "pitch_zeta", "front_hop_hz", "rear_hop_zeta"):
        np.testing.assert_allclose(b[col], a[col], rtol=1e-6, atol=1e-9, equal_nan=True, err_msg=col)
    assert b.summary["onset_kph"] == pytest.approx(a.summary["onset_kph"], abs=1e-6)
    ra, rb = ridecalc.simulate(corner, seeds=1, duration_s=6), ridecalc.simulate(heave, seeds=1, duration_s=6)
    np.testing.assert_allclose(rb.frh_mm, ra.frh_mm, rtol=0, atol=1e-6)
    # and without the corner damper nor the heave damper the front is less damped: it acts
    none = with_heave_damper(tmp_path, "none", "    damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}\n")
    assert np.nanmin(ridecalc.stability(none).front_hop_zeta) < np.nanmin(b.front_hop_zeta)


def test_check_shows_the_heave_damper(tmp_path):
    s = with_heave_damper(tmp_path, "h", "    third_element: {spring_n_per_mm: 50, damper: {bump_n_s_per_mm: 5, "
                                         "rebound_n_s_per_mm: 7}}\n")
    from ridecalc.output import mapreport

    rows = dict((r[0], r[1]) for r in mapreport.check_report(s)[0].rows)
    assert rows["suspension.front.third_element.damper.bump_n_s_per_mm"] == 5
    assert ridecalc.set_values(s, {"suspension.front.third_element.damper.rebound_n_s_per_mm": 9}) \
        .suspension.front.third_element.damper.rebound_n_s_per_mm == 9


# --- inerters and a tuned mass damper against hand-derived linear models --------------------------
QUARTER = """\
name: plain quarter car
model: quarter_car
mass: {{sprung_kg: 250, unsprung_kg: 35}}
suspension: {{spring_n_per_mm: {k}, motion_ratio: {mr}, inerter_kg: {b}, inerter_damping_n_s_per_mm: {cp},
             damper: {{bump_n_s_per_mm: {c}, rebound_n_s_per_mm: {c}}}}}
tyre: {{vertical_stiffness_n_per_mm: 200}}
aero: {{upper_czs_m2: 0.0, floor: {{file: floor.csv}}}}
static_ride_height_mm: 60
{extra}
"""
MS, MU, KS, KT = 250.0, 35.0, 30e3, 200e3


def quarter(tmp_path, b=0.0, c=0.0, mr=1.0, cp=0.0, extra=""):
    (tmp_path / "floor.csv").write_text("rh_mm,czs_m2\n0,0\n10,0\n20,0\n100,0\n")
    p = tmp_path / "q.yaml"
    p.write_text(QUARTER.format(b=b, c=c, mr=mr, cp=cp, extra=extra, k=30))
    return ridecalc.load_setup(p)


def modes_of(M, C, K):
    """Oscillatory eigenvalues of M q'' + C q' + K q = 0, by frequency: (Hz, damping ratio)."""
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 1e-9]
    lam = lam[np.argsort(lam.imag)]
    return lam.imag / (2 * np.pi), -lam.real / np.abs(lam)


def test_quarter_car_inerter_frequencies_from_the_two_mass_system(tmp_path):
    """Inertance b at the spring, motion ratio 1.25: the wheel sees b / MR^2 in the mass matrix,
    [[ms + B, -B], [-B, mu + B]], with the wheel rate k / MR^2; body and wheel-hop frequencies."""
    from ridecalc.analysis import runs

    mr, b = 1.25, 60.0
    st, _ = runs.stability_of([quarter(tmp_path, b=b, mr=mr)], [0.0])
    B, k = b / mr ** 2, KS / mr ** 2
    M = np.array([[MS + B, -B], [-B, MU + B]])
    K = np.array([[k, -k], [-k, k + KT]])
    hz, _ = modes_of(M, np.zeros((2, 2)), K)
    np.testing.assert_allclose(st.freq_hz[0, 0], hz, rtol=1e-6)
    # the inerter lowers the wheel hop (it adds mass to the relative motion) but not to zero
    st0, _ = runs.stability_of([quarter(tmp_path, mr=mr)], [0.0])
    assert st.freq_hz[0, 0, 1] < 0.9 * st0.freq_hz[0, 0, 1]


def test_quarter_car_inerter_with_dampers_from_its_characteristic_equation(tmp_path):
    """Damper 2 N s/mm and the inerter's parasitic 0.5 N s/mm, both at the spring (MR 1.1)."""
    from ridecalc.analysis import runs

    mr, b, c, cp = 1.1, 40.0, 2.0, 0.5
    st, _ = runs.stability_of([quarter(tmp_path, b=b, c=c, mr=mr, cp=cp)], [0.0])
    B, k, cw = b / mr ** 2, KS / mr ** 2, (c + cp) * 1e3 / mr ** 2
    hz, zeta = modes_of(np.array([[MS + B, -B], [-B, MU + B]]), np.array([[cw, -cw], [-cw, cw]]),
                        np.array([[k, -k], [-k, k + KT]]))
    np.testing.assert_allclose(st.freq_hz[0, 0], hz, rtol=1e-6)
    np.testing.assert_allclose(st.zeta[0, 0], zeta, rtol=1e-5)


def test_quarter_car_mass_damper_from_the_three_mass_system(tmp_path):
    """A 12 kg damper tuned to 1.6 Hz with 10 % damping on a 250 kg sprung mass: the body moving
    on its own is 238 kg; the three-mass system's modes (body, wheel hop, damper)."""
    from ridecalc.analysis import runs

    md, f, zd = 12.0, 1.6, 0.1
    s = quarter(tmp_path, c=1.5, extra=f"mass_damper: {{mass_kg: {md}, frequency_hz: {f}, damping_ratio: {zd}}}")
    st, _ = runs.stability_of([s], [0.0])
    assert st.names == ("body", "wheel hop", "mass damper")
    w = 2 * np.pi * f
    kd, cd, c = md * w * w, 2 * zd * md * w, 1.5e3
    # coordinates: body, wheel, damper mass (absolute)
    M = np.diag([MS - md, MU, md])
    K = np.array([[KS + kd, -KS, -kd], [-KS, KS + KT, 0], [-kd, 0, kd]])
    C = np.array([[c + cd, -c, -cd], [-c, c, 0], [-cd, 0, cd]])
    hz, zeta = modes_of(M, C, K)
    got = np.sort(st.freq_hz[0, 0])
    np.testing.assert_allclose(got, hz, rtol=1e-6)
    np.testing.assert_allclose(st.zeta[0, 0][np.argsort(st.freq_hz[0, 0])], zeta, rtol=1e-5)


def _undamped_gp2(tmp_path, extra="", front="", rear=""):
    p = tmp_path / "undamped.yaml"
    p.write_text(f"car: {CONFIGS / 'gp2_car.yaml'}\nstatic_ride_height_mm: {{front: 14, rear: 35}}\n"
                 f"suspension: {{front: {{damper: {{bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}}{front}}},\n"
                 f"             rear: {{damper: {{bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}}{rear}}}}}\n" + extra)
    return ridecalc.load_setup(p)


def _gp2_matrices(batch, ms_alone=None):
    """The GP2 car's 4 x 4 mass and stiffness matrices at rest (no aero at 0 kph), undamped, in
    (heave, pitch, front axle, rear axle); the wheel rates and masses of tests/test_stability."""
    a, bb = batch.col("a")[0], batch.col("b")[0]
    kf, kr = 2 * 700e3 / 1.6 ** 2, 2 * 500e3 / 1.5 ** 2
    ktf, ktr = 2 * 320e3, 2 * 340e3
    K = np.array([[kf + kr, kf * a - kr * bb, -kf, -kr],
                  [kf * a - kr * bb, kf * a * a + kr * bb * bb, -kf * a, kr * bb],
                  [-kf, -kf * a, kf + ktf, 0], [-kr, kr * bb, 0, kr + ktr]])
    M = np.diag([batch.col("m_sprung")[0], 900.0, 36.0, 44.0])
    g = {0: np.array([-1.0, -a, 1.0, 0.0]), 1: np.array([-1.0, bb, 0.0, 1.0])}  # wheel travel per coordinate
    return M, K, g


def test_half_car_inerters_in_the_mass_matrix(tmp_path):
    """A front inerter (80 kg at the spring, MR 1.6), a rear one (50 kg, MR 1.5) and a rear heave
    inerter (30 kg at its ratio 1.2): M + sum_i B_i g_i g_i' with g_i the axle's wheel travel per
    coordinate, B_front = 2 x 80 / 1.6^2, B_rear = 2 x 50 / 1.5^2 + 30 / 1.2^2."""
    from ridecalc.analysis import runs

    s = _undamped_gp2(tmp_path, front=", inerter_kg: 80", rear=", inerter_kg: 50, third_element: "
                                                               "{spring_n_per_mm: 0, motion_ratio: 1.2, inerter_kg: 30}")
    b = aeromaps.batch([s])
    st, _ = runs.stability_of([s], [0.0])
    M, K, g = _gp2_matrices(b)
    M = M + 2 * 80 / 1.6 ** 2 * np.outer(g[0], g[0]) + (2 * 50 / 1.5 ** 2 + 30 / 1.2 ** 2) * np.outer(g[1], g[1])
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    np.testing.assert_allclose(np.sort(st.freq_hz[0, 0]), w / (2 * np.pi), rtol=1e-6)
    np.testing.assert_allclose(st.zeta[0, 0], 0.0, atol=1e-7)


def test_half_car_mass_damper_off_the_cg(tmp_path):
    """A 15 kg damper at 6 Hz, 1.2 m ahead of the sprung CG, part of the sprung mass and its
    inertia: the body alone is ms - 15 kg with the mass matrix [[ms - m, -m x], [-m x, I - m x^2]]
    about the sprung CG; the damper (absolute coordinate) on k_d to the body point z + x theta."""
    from ridecalc.analysis import runs

    md, f, x = 15.0, 6.0, 1.2
    s = _undamped_gp2(tmp_path, f"mass_damper: {{mass_kg: {md}, frequency_hz: {f}, damping_ratio: 0, "
                                f"x_from_cg_m: {x}}}\n")
    b = aeromaps.batch([s])
    st, _ = runs.stability_of([s], [0.0])
    M4, K4, _ = _gp2_matrices(b)
    ms, inertia = M4[0, 0], M4[1, 1]
    kd = md * (2 * np.pi * f) ** 2
    M = np.zeros((5, 5))
    M[:4, :4] = M4
    M[:2, :2] = [[ms - md, -md * x], [-md * x, inertia - md * x * x]]
    M[4, 4] = md
    p = np.array([1.0, x, 0, 0, -1.0])  # spring stretch: body point minus the damper's position
    K = np.zeros((5, 5))
    K[:4, :4] = K4
    K += kd * np.outer(p, p)
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    np.testing.assert_allclose(np.sort(st.freq_hz[0, 0]), w / (2 * np.pi), rtol=1e-6)
    # locked (a stiff damper spring), the car is the car without it
    locked = _undamped_gp2(tmp_path, f"mass_damper: {{mass_kg: {md}, frequency_hz: 200, damping_ratio: 0, "
                                     f"x_from_cg_m: {x}}}\n")
    plain = _undamped_gp2(tmp_path)
    a, _ = runs.stability_of([locked], [0.0])
    c, _ = runs.stability_of([plain], [0.0])
    np.testing.assert_allclose(a.freq_hz[0, 0, :4], c.freq_hz[0, 0], rtol=2e-3)


def test_devices_leave_the_quasi_static_solve_alone(tmp_path):
    """Inerters and a mass damper carry no static load: every solve column is the car's without."""
    plain = ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml")
    p = tmp_path / "dev.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\nsuspension: {{front: {{inerter_kg: 40, "
                 "inerter_damping_n_s_per_mm: 1}, rear: {inerter_kg: 60}}\n"
                 "mass_damper: {mass_kg: 10, frequency_hz: 7, damping_ratio: 0.15, x_from_cg_m: 1.5}\n")
    dev = ridecalc.load_setup(p)
    a, b = ridecalc.solve(plain), ridecalc.solve(dev)
    for col in ("frh_mm", "rrh_mm", "downforce_n", "balance_front_pct", "drag_n"):
        np.testing.assert_array_equal(getattr(b, col), getattr(a, col), err_msg=col)


def test_the_inerter_term_of_a_changing_motion_ratio_conserves_energy(tmp_path):
    """A tabled motion ratio makes the inerter's force b s (s w'' + s' w'^2): without the second
    term the energy (with the inerter's 1/2 b (s w')^2) would not be conserved. Undamped quarter
    car at rest released 15 mm off its equilibrium, integrated by scipy on our right-hand side."""
    from scipy.integrate import solve_ivp

    from ridecalc.analysis import quasistatic as qs
    from ridecalc.physics.dynamics import Q_VZ, Q_VZU, Q_Z, Q_ZU, inputs, rhs_one
    from ridecalc.physics.elements import G, motion_ratio_map

    (tmp_path / "floor.csv").write_text("rh_mm,czs_m2\n0,0\n10,0\n20,0\n100,0\n")
    p = tmp_path / "q.yaml"
    p.write_text(QUARTER.format(b=80.0, c=0.0, mr="[[0, 1.0], [40, 1.3], [100, 1.8]]", cp=0.0, extra="", k=150))
    s = ridecalc.load_setup(p)
    b = aeromaps.batch([s])
    car = b.arrays
    x0 = qs.solve_model(b, [0.0]).states(b)[0, 0]
    x0[Q_Z] += 0.015
    u = inputs()
    c = b.corner[0, 0]
    dtab = b.dtab[0, 0]
    k, pre, kt = c["spring"]["k"], c["spring"]["preload"], c["tyre"]["k0"]

    def energy(x):
        w = c["w_static"] + x[Q_ZU] - x[Q_Z]
        d, sl, _ = motion_ratio_map(w, dtab)
        dr = c["dr_static"] - x[Q_ZU]
        vw = x[Q_VZU] - x[Q_VZ]
        return (0.5 * MS * x[Q_VZ] ** 2 + 0.5 * MU * x[Q_VZU] ** 2 + 0.5 * 80.0 * (sl * vw) ** 2
                + pre * d + 0.5 * k * d * d + 0.5 * kt * dr * dr + G * (MS * x[Q_Z] + MU * x[Q_ZU]))

    sol = solve_ivp(lambda t, x: rhs_one(car, 0, x, u)[0], (0, 2.0), x0, method="DOP853", rtol=1e-11, atol=1e-13,
                    t_eval=np.linspace(0, 2.0, 400))
    e = np.array([energy(x) for x in sol.y.T])
    swing = 0.5 * 150e3 / 1.3 ** 2 * 0.015 ** 2  # the size of the energy that moves between kinetic and potential
    ke = 0.5 * MS * sol.y[Q_VZ] ** 2
    assert ke.max() > 0.3 * swing            # it really oscillated
    assert np.ptp(e) < 1e-6 * swing


def _linear_vs_kernel(setup, v_kph, duration_s, kick):
    """The time-domain kernel from the equilibrium kicked by ``kick`` (a state offset) at constant
    speed on a flat road, and the linearisation's response exp(J t) kick at the same times."""
    from scipy.linalg import expm

    from ridecalc.analysis import runs, simulation
    from ridecalc.analysis.stability_analysis import jacobians
    from ridecalc.physics import inputs

    b, res = runs.solve([setup], [v_kph])
    x_eq = res.states(b)
    jac = np.zeros(x_eq.shape[:2] + (x_eq.shape[2],) * 2)
    jacobians(b.arrays, np.ascontiguousarray(x_eq), np.array([v_kph / 3.6]), jac)
    L = setup.wheelbase_m if b.model.half else 0.0
    drv = inputs.drive(inputs.constant(v_kph, duration_s), inputs.RoadSpec(), L, 0.0005, duration_s)
    sim = simulation.run(b, drv, 0.005, (x_eq[:, 0] + kick)[:, :].copy())
    t = sim.t_s
    lin = np.array([expm(jac[0, 0] * ti) @ kick for ti in t])  # (T, n) state offsets
    return b, x_eq[0, 0], sim, t, lin


def test_the_time_domain_follows_the_linearisation_with_every_device(tmp_path):
    """#2 with inerters (front, rear, heave), a heave damper and a mass damper, dampers made
    symmetric (a bump/rebound kink is not linear at any amplitude): kicked 0.05 mm in heave at
    230 kph, the kernel's front ride height follows exp(J t) to 1 % of its swing."""
    p = tmp_path / "all.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\nname: all devices\n"
                 "suspension:\n"
                 "  front: {damper: {bump_n_s_per_mm: 10, rebound_n_s_per_mm: 10}, inerter_kg: 40,\n"
                 "          third_element: {spring_n_per_mm: 0, motion_ratio: 1.2, inerter_kg: 20,\n"
                 "                          damper: {bump_n_s_per_mm: 3, rebound_n_s_per_mm: 3}}}\n"
                 "  rear: {damper: {bump_n_s_per_mm: 8, rebound_n_s_per_mm: 8}, inerter_kg: 60,\n"
                 "         inerter_damping_n_s_per_mm: 0.5}\n"
                 "mass_damper: {mass_kg: 10, frequency_hz: 6.5, damping_ratio: 0.12, x_from_cg_m: 1.0}\n")
    s = ridecalc.load_setup(p)
    from ridecalc.physics.dynamics import X_MD, X_TH, X_Z

    kick = np.zeros(12)
    kick[X_Z] = 5e-5
    b, x_eq, sim, t, lin = _linear_vs_kernel(s, 230.0, 1.5, kick)
    a = b.col("a")[0]
    frh_lin = (x_eq[X_Z] + lin[:, X_Z] + a * (x_eq[X_TH] + lin[:, X_TH]) + b.col("rh_static", 0)[0])
    swing = np.ptp(frh_lin)
    assert swing > 5e-5
    assert np.abs(sim["frh"][0] - frh_lin).max() < 0.01 * swing
    assert np.abs(lin[:, X_MD]).max() > 1e-5   # the damper really moved


def test_the_time_domain_grows_at_the_linearisation_s_rate_near_an_onset(tmp_path):
    """The article's dynamic quarter car with an inerter and a mass damper, 8 kph past its linear
    onset: kicked 0.01 mm, the kernel's oscillation grows at the rate of the least damped eigenvalue
    (0.81 1/s; within 1 %: 0.01 % is measured, 5 % once it is 9 mm)."""
    from scipy.signal import find_peaks

    from ridecalc.analysis import runs
    from ridecalc.physics.dynamics import Q_Z

    p = tmp_path / "q.yaml"
    p.write_text(f"car: {CONFIGS / 'quarter_dynamic.yaml'}\nsuspension: {{inerter_kg: 15}}\n"
                 "mass_damper: {mass_kg: 6, frequency_hz: 6, damping_ratio: 0.1}\n")
    s = ridecalc.load_setup(p)
    grid = np.arange(100.0, 250.0, 1.0)
    st, _ = runs.stability_of([s], grid)
    onset = st.onset_kph[0]
    assert np.isfinite(onset)
    v = float(np.round(onset + 8))
    st, _ = runs.stability_of([s], [v])
    k = int(np.nanargmin(st.zeta[0, 0]))
    z, fd = st.zeta[0, 0, k], 2 * np.pi * st.freq_hz[0, 0, k]
    sigma = -z * fd / np.sqrt(1 - z * z)
    assert sigma > 0.2
    kick = np.zeros(7)
    kick[Q_Z] = 1e-5
    b, x_eq, sim, t, lin = _linear_vs_kernel(s, v, 6.0, kick)
    y = sim["frh"][0] - (x_eq[Q_Z] + b.col("rh_static", 0)[0])
    later = t > 1.0  # the faster modes gone
    peaks, _ = find_peaks(np.abs(y[later]))
    slope = np.polyfit(t[later][peaks], np.log(np.abs(y[later][peaks])), 1)[0]
    assert slope == pytest.approx(sigma, rel=0.01)


def test_a_mass_damper_the_body_cannot_carry_is_refused_with_its_key(tmp_path):
    from ridecalc.errors import InputError

    for text, key, words in (
            ("mass_damper: {mass_kg: 700, frequency_hz: 7, damping_ratio: 0.1}", "mass_damper.mass_kg", "lighter"),
            ("mass_damper: {mass_kg: 100, frequency_hz: 7, damping_ratio: 0.1, x_from_cg_m: 3.5}",
             "mass_damper.x_from_cg_m", "pitch inertia"),
            ("suspension: {rear: {inerter_kg: -5}}", "suspension.rear.inerter_kg", "greater than or equal")):
        p = tmp_path / "bad.yaml"
        p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\n{text}\n")
        with pytest.raises(InputError) as exc:
            ridecalc.load_setup(p)
        msg = "\n".join([str(exc.value)] + list(exc.value.problems or []))
        assert key in msg and words in msg, msg
    p = tmp_path / "q.yaml"
    p.write_text(f"car: {CONFIGS / 'quarter_dynamic.yaml'}\n"
                 "mass_damper: {mass_kg: 5, frequency_hz: 7, damping_ratio: 0.1, x_from_cg_m: 0.5}\n")
    with pytest.raises(InputError) as exc:
        ridecalc.load_setup(p)
    assert "no pitch" in "\n".join(exc.value.problems)


def test_studies_and_the_optimiser_take_the_devices_keys():
    """A study of the bundled mass-damper car's tuning, and of the inerter on #2; the optimiser
    searches the damper's frequency; the onsets move with the keys."""
    md = ridecalc.sweep(CONFIGS / "setup2_mass_damper.yaml", vary={"mass_damper.mass_kg": [5, 20]},
                        time_domain=False)
    onset = md["stability_onset_kph"]
    assert onset[1] > onset[0] + 20   # 20 kg delays it more than 5 kg
    inr = ridecalc.sweep(CONFIGS / "setup2_porpoising.yaml", vary={"suspension.rear.inerter_kg": [0, 400]},
                         time_domain=False)
    assert inr["stability_onset_kph"][1] > inr["stability_onset_kph"][0] + 10
    plain = ridecalc.stability(CONFIGS / "setup2_porpoising.yaml").summary["onset_kph"]
    assert inr["stability_onset_kph"][0] == pytest.approx(plain, abs=0.1)  # on the sweep's own speed grid
    # the damper's tuning does not move the downforce: where the rule holds either way it stays as it was
    # (the search's population drifts on a flat key; a reviewer found 7.5 -> 7.585 Hz in best.yaml)
    opt = ridecalc.optimise(CONFIGS / "setup2_mass_damper.yaml", vary={"mass_damper.frequency_hz": (6.0, 9.0),
                                                                        "static_ride_height_mm.front": (10, 20, 1),
                                                                        "static_ride_height_mm.rear": (35, 50, 1)},
                            budget=90, seed=1, time_domain=False)
    assert list(opt["key"]) == ["mass_damper.frequency_hz", "static_ride_height_mm.front",
                                "static_ride_height_mm.rear"]
    best = dict(zip(opt["key"], opt["best"]))
    assert best["static_ride_height_mm.rear"] != 35            # the height moved: it buys downforce
    assert best["mass_damper.frequency_hz"] == 7.5, best       # the tuning bought nothing: left as it was


def test_check_shows_the_devices():
    from ridecalc.output import mapreport

    s = ridecalc.set_values(ridecalc.load_setup(CONFIGS / "setup2_mass_damper.yaml"),
                            {"suspension.rear.inerter_kg": 90})
    rows = dict((r[0], r[1]) for r in mapreport.check_report(s)[0].rows)
    assert rows["mass_damper.frequency_hz"] == 7.5
    assert rows["derived.rear.axle_inertance_at_wheel_kg"] == pytest.approx(2 * 90 / 1.5 ** 2)
    assert rows["derived.mass_damper.spring_n_per_mm"] == pytest.approx(10 * (2 * np.pi * 7.5) ** 2 / 1e3)
    assert rows["derived.mass_damper.body_alone_kg"] == pytest.approx(700 - 2 * 18 - 2 * 22 - 10)


def test_a_mass_damper_too_fast_for_the_step_is_refused_and_one_without_mass_is_no_root(tmp_path):
    """A reviewer's finding: 100 Hz at damping ratio 5 has a root at -6200 1/s, beyond RK4 at 1 ms,
    and the run blamed the car. Refused at load, naming the step that would do; and a point of a
    study with mass_kg 0 has the plain car's largest real root (its resting states out of the way)."""
    from ridecalc.analysis import runs
    from ridecalc.errors import InputError

    p = tmp_path / "fast.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_mass_damper.yaml'}\nmass_damper: {{frequency_hz: 100, damping_ratio: 5}}\n")
    with pytest.raises(InputError) as exc:
        ridecalc.load_setup(p)
    msg = "\n".join(exc.value.problems)
    assert "mass_damper.damping_ratio" in msg and "integration.step_s" in msg  # overdamped: its ratio
    p.write_text(f"car: {CONFIGS / 'setup2_mass_damper.yaml'}\nmass_damper: {{frequency_hz: 100, damping_ratio: 5}}\n"
                 "integration: {step_s: 0.0002}\n")
    assert ridecalc.load_setup(p).mass_damper.damping_ratio == 5
    md = ridecalc.load_setup(CONFIGS / "setup2_mass_damper.yaml")
    none = ridecalc.set_values(md, {"mass_damper.mass_kg": 0})
    st, _ = runs.stability_of([none, md], [0.0, 250.0])
    plain, _ = runs.stability_of([ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml")], [0.0, 250.0])
    np.testing.assert_array_equal(st.max_real_eig[0], plain.max_real_eig[0])
    np.testing.assert_array_equal(st.freq_hz[0, :, :4], plain.freq_hz[0])


def test_simulate_reports_the_mass_damper_s_travel():
    """The stroke a mass damper needs (not limited in the model): a trace column and the summary's
    largest travel over the roads; no such column for a car without one."""
    sim = ridecalc.simulate(CONFIGS / "setup2_mass_damper.yaml", duration_s=4, seeds=2)
    travel = sim["mass_damper_travel_mm"]
    assert np.abs(travel).max() > 0.01
    assert sim.summary["mass_damper_stroke_mm"] >= np.abs(travel).max() - 1e-9
    plain = ridecalc.simulate(CONFIGS / "setup2_porpoising.yaml", duration_s=4, seeds=1)
    assert "mass_damper_travel_mm" not in plain.columns and "mass_damper_stroke_mm" not in plain.summary


def test_a_motion_too_fast_for_the_step_is_the_integrator_s_not_the_car_s(tmp_path, capsys):
    """A reviewer's finding: a 400 N s/mm parasitic damping makes a root the 1 ms step cannot
    follow, at half the step neither, and the run said "the car itself is unstable". The
    linearisation's fastest root says it is the step, and which step will do; that step runs."""
    from ridecalc import cli

    p = tmp_path / "stiff.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\nsuspension: {{front: {{inerter_damping_n_s_per_mm: 400}}}}\n")
    assert cli.main(["simulate", str(p), "--duration", "1", "--seeds", "1"]) == 3
    err = capsys.readouterr().err
    assert "numerical instability" in err and "the car itself is unstable" not in err
    step = float(err.split("set integration.step_s to ")[1].split(" s")[0])
    assert step < 0.001
    p.write_text(p.read_text() + f"integration: {{step_s: {step}}}\n")
    assert cli.main(["simulate", str(p), "--duration", "1", "--seeds", "1"]) == 0


def test_a_mass_damper_far_from_the_cg_too_fast_for_the_step_names_its_place(tmp_path):
    from ridecalc.errors import InputError

    p = tmp_path / "far.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\n"
                 "mass_damper: {mass_kg: 10, frequency_hz: 7.5, damping_ratio: 0.15, x_from_cg_m: 9.4}\n")
    with pytest.raises(InputError) as exc:
        ridecalc.load_setup(p)
    msg = "\n".join(exc.value.problems)
    assert "mass_damper.x_from_cg_m" in msg and "nearer the CG" in msg
