"""Time-domain models: the fixed-step integrator against scipy, step halving, equilibrium."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from scipy.integrate import solve_ivp

from ridecalc.analysis import aeromaps, simulation
from ridecalc.analysis import quasistatic as qs
from ridecalc.input.config import load_setup
from ridecalc.physics import car as carmod
from ridecalc.physics import inputs
from ridecalc.physics.dynamics import inputs as rhs_inputs
from ridecalc.physics.dynamics import rhs_one
from ridecalc.physics.models import HALF


def _bump_road(v_kph, at_s=0.3, h_m=0.004, length_m=1.0):
    return inputs.RoadSpec(bumps=(inputs.Bump(h_m, length_m, None, at_s),))


def _bump_height(s, start, h, length):
    u = s - start
    return np.where((u >= 0) & (u <= length), 0.5 * h * (1 - np.cos(2 * np.pi * u / length)), 0.0)


def _bump_rate(s, start, h, length, v):
    u = s - start
    return np.where((u >= 0) & (u <= length), 0.5 * h * np.sin(2 * np.pi * u / length) * 2 * np.pi / length * v, 0.0)


def _reference(b, setup, v_kph, duration, x0, at_s=0.3, h=0.004, length=1.0):
    """scipy's DOP853 at tight tolerance on the same right-hand side, analytic road input."""
    v = v_kph / 3.6
    start = at_s * v
    L = setup.wheelbase_m if b.model is HALF else 0.0
    car = b.arrays

    def f(t, x):
        d = v * t
        zf, zr = _bump_height(d, start, h, length), _bump_height(d - L, start, h, length)
        vzf, vzr = _bump_rate(d, start, h, length, v), _bump_rate(d - L, start, h, length, v)
        dx, _ = rhs_one(car, 0, x, rhs_inputs(v, 0.0, float(zf), float(zr), float(vzf), float(vzr)))
        return dx

    t_eval = np.arange(0, duration + 1e-12, 0.005)
    sol = solve_ivp(f, (0, duration), x0, method="DOP853", rtol=1e-11, atol=1e-13, t_eval=t_eval)
    assert sol.success, sol.message
    return sol


def _ours(b, setup, v_kph, duration, step, x0, at_s=0.3, h=0.004, length=1.0):
    road = inputs.RoadSpec(bumps=(inputs.Bump(h, length, None, at_s),))
    L = setup.wheelbase_m if b.model is HALF else 0.0
    drv = inputs.drive(inputs.constant(v_kph, duration), road, L, step, duration)
    return simulation.run(b, drv, 0.005, x0[None, :].copy())


@pytest.fixture(scope="module")
def setup2():
    s = load_setup(CONFIGS / "setup2_porpoising.yaml")
    return s, aeromaps.batch([s])


def test_half_car_matches_solve_ivp(setup2):
    s, b = setup2
    x0 = qs.equilibrium_states(b, qs.solve(b, [230.0]))[0, 0]
    ref = _reference(b, s, 230.0, 1.5, x0)
    ours = _ours(b, s, 230.0, 1.5, 0.0005, x0)
    zb_f = ref.y[0] + b.col("a")[0] * ref.y[1]
    frh_ref = b.col("rh_static", 0)[0] + zb_f - _bump_height(230 / 3.6 * ref.t, 0.3 * 230 / 3.6, 0.004, 1.0)
    err = np.abs(ours["frh"][0] - frh_ref).max()
    swing = np.ptp(frh_ref)
    assert swing > 1e-3                 # the bump really moved the car
    assert err < 1e-6                   # < 0.001 mm over the run
    # the lagged aero state too
    assert np.abs(ours["aero_f"][0] - ref.y[8]).max() < 1e-3 * np.abs(ref.y[8]).max()


def test_halving_the_step_shows_fourth_order(setup2):
    s, b = setup2
    x0 = qs.equilibrium_states(b, qs.solve(b, [230.0]))[0, 0]
    ref = _reference(b, s, 230.0, 1.0, x0)
    zb_f = ref.y[0] + b.col("a")[0] * ref.y[1]
    frh_ref = b.col("rh_static", 0)[0] + zb_f - _bump_height(230 / 3.6 * ref.t, 0.3 * 230 / 3.6, 0.004, 1.0)
    errs = [np.abs(_ours(b, s, 230.0, 1.0, h, x0)["frh"][0] - frh_ref).max() for h in (0.0025, 0.00125)]
    # bump-stop contact and the bump/rebound damper kink are not smooth, so RK4 loses some of its
    # order there; halving the step must still cut the error several times
    assert errs[1] < errs[0] / 3
    assert errs[1] < 2e-7


def test_halving_the_step_on_a_smooth_quarter_car_is_fourth_order():
    # flat road, symmetric damper, no bump stop, C2 floor spline, released 2 mm off equilibrium:
    # nothing non-smooth on the path, so the error must fall by 2^4
    s = load_setup(CONFIGS / "quarter_dynamic.yaml")
    b = aeromaps.batch([s])
    x0 = qs.solve_model(b, [200.0]).states(b)[0, 0]
    x0[0] += 0.002
    ref = _reference(b, s, 200.0, 1.0, x0, h=0.0)
    rh_ref = b.col("rh_static", 0)[0] + ref.y[0]
    errs = [np.abs(_ours(b, s, 200.0, 1.0, h, x0, h=0.0)["frh"][0] - rh_ref).max()
            for h in (0.0025, 0.00125)]
    assert 12 < errs[0] / errs[1] < 20


def test_quarter_car_with_unsteady_aero_matches_solve_ivp():
    s = load_setup(CONFIGS / "quarter_dynamic.yaml")
    b = aeromaps.batch([s])
    x0 = qs.solve_model(b, [200.0]).states(b)[0, 0]
    ref = _reference(b, s, 200.0, 1.5, x0, h=0.01)
    ours = _ours(b, s, 200.0, 1.5, 0.0005, x0, h=0.01)
    rh_ref = b.col("rh_static", 0)[0] + ref.y[0] - _bump_height(200 / 3.6 * ref.t, 0.3 * 200 / 3.6, 0.01, 1.0)
    assert np.ptp(rh_ref) > 5e-3
    assert np.abs(ours["frh"][0] - rh_ref).max() < 1e-6


def test_constant_speed_settles_on_the_quasi_static_solution():
    s = load_setup(CONFIGS / "setup1_baseline.yaml")
    b = aeromaps.batch([s])
    x_start = qs.equilibrium_states(b, qs.solve(b, [150.0]))[0, 0]   # from another speed's equilibrium
    target = qs.solve(b, [200.0])
    drv = inputs.drive(inputs.constant(200.0, 14.0), inputs.RoadSpec(), s.wheelbase_m, 0.001, 14.0)
    out = simulation.run(b, drv, 0.005, x_start[None, :].copy())
    assert abs(out["frh"][0, 0] - target["frh"][0, 0]) > 1e-4         # it had somewhere to go
    assert abs(out["frh"][0, -1] - target["frh"][0, 0]) < 1e-9        # 1e-6 mm
    assert abs(out["rrh"][0, -1] - target["rrh"][0, 0]) < 1e-9
    assert out["aero_f"][0, -1] == pytest.approx(target["aero_f"][0, 0], rel=1e-9)


def test_batch_runs_each_setup_as_if_alone(setup2):
    s, _ = setup2
    other = carmod.with_static_heights(s, 19.0, 45.0)
    drv = inputs.drive(inputs.ramp(200, 260, 3.0), inputs.RoadSpec(rough_gd_m3=16e-6, rough_scale=0.02),
                       s.wheelbase_m, 0.001, 3.0)
    both = simulation.run(aeromaps.batch([s, other]), drv, 0.005)
    alone = simulation.run(aeromaps.batch([other]), drv, 0.005)
    np.testing.assert_array_equal(both.data[1], alone.data[0])


def test_inertial_pitch_under_acceleration():
    s = load_setup(CONFIGS / "setup1_baseline.yaml")
    b = aeromaps.batch([s])
    x = qs.equilibrium_states(b, qs.solve(b, [150.0]))[0, 0]
    still, _ = rhs_one(b.arrays, 0, x, rhs_inputs(v=150 / 3.6))
    accel, _ = rhs_one(b.arrays, 0, x, rhs_inputs(v=150 / 3.6, acc=5.0))
    expected = s.mass.total_kg * 5.0 * s.mass.cg_height_m / s.mass.sprung_pitch_inertia_kg_m2
    assert accel[5] - still[5] == pytest.approx(expected)   # nose-up pitch acceleration


def test_tyre_lifts_off_instead_of_pulling():
    from ridecalc.physics.elements import tyre_force

    assert tyre_force(-0.001, 50.0, 320e3, 12.5, 0.0, -2.2e-7, 0.0) == 0.0
    assert tyre_force(0.005, 0.0, 320e3, 12.5, 0.0, -2.2e-7, 0.0) == pytest.approx(1600.0)


def test_an_accelerating_start_has_no_start_up_transient(setup2):
    s, b = setup2
    drv = inputs.drive(inputs.ramp(150, 300, 20), inputs.RoadSpec(), s.wheelbase_m, 0.001, 0.5)
    out = simulation.run(b, drv, 0.005)
    assert drv.a[0] > 2.0                                 # 7.5 kph/s
    assert abs(out["accel"][0, 0]) < 1e-9                 # g: it starts at rest under the inertial pitch
    # starting from the constant-speed equilibrium instead kicks the pitch mode
    x_qs = qs.equilibrium_states(b, qs.solve(b, [150.0]))[:, 0, :]
    kicked = simulation.run(b, drv, 0.005, x_qs)
    assert np.ptp(out["pitch"][0]) < np.ptp(kicked["pitch"][0]) / 5


@pytest.mark.parametrize("config", ["setup2_porpoising", "quarter_dynamic", "setup1_baseline"])
def test_the_start_at_rest_is_the_root_scipy_finds(config):
    """The compiled Newton of the start (settle_runs) against scipy's hybr on the same equations:
    the positions' accelerations and the lags' rates zero under an accelerating start on a road
    that is not flat under the axles (setup 1 has no aero lag: its lag states do not lag)."""
    from scipy.optimize import root

    from ridecalc.analysis import runs

    s = load_setup(CONFIGS / f"{config}.yaml")
    b = runs.car_batch([s])
    lay = b.model
    road = inputs.RoadSpec(rough_gd_m3=64e-6, rough_scale=0.02, seed=3)
    drv = inputs.drive(inputs.ramp(150, 300, 20), road, 0.0 if lay is not HALF else s.wheelbase_m, 0.001, 1.0)
    assert drv.a[0] > 2.0 and abs(drv.z_front[0]) > 1e-4
    x0 = simulation.initial_state(b, 150.0, drv.z_front[0], drv.z_rear[0])
    ours = simulation.settle(b, drv, x0)
    free = list(range(lay.n_positions)) + lay.lag_states
    u = rhs_inputs(drv.v[0], drv.a[0], drv.z_front[0], drv.z_rear[0], drv.vz_front[0], drv.vz_rear[0])

    def resid(w):
        x = x0[0].copy()
        x[free] = w
        dx, _ = rhs_one(b.arrays, 0, x, u)
        return np.concatenate([dx[lay.n_positions:2 * lay.n_positions], dx[lay.lag_states] / 1e3])

    ref = root(resid, x0[0][free], method="hybr", options={"xtol": 1e-14})
    assert np.abs(resid(ours[0][free])).max() < 1e-8               # m/s^2: at rest
    if lay is HALF:  # the inertial pitch moves it from the quasi-static guess (a quarter car has none)
        assert np.abs(ours[0][free] - x0[0][free]).max() > 1e-7
    np.testing.assert_allclose(ours[0][:lay.n_positions], ref.x[:lay.n_positions], rtol=0, atol=1e-12)  # m
    np.testing.assert_allclose(ours[0][lay.lag_states], ref.x[lay.n_positions:], rtol=1e-10)
