"""Time-domain speed: one 20 s ramp of the half car at the default 1 ms step, a batch of 81 setups,
and scipy's solve_ivp per setup on the same right-hand side, in the same process.

solve_ivp is timed on a few setups and scaled to 81 (it takes minutes otherwise); the figure
printed says so. Run: python benchmarks/bench_dynamics.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from ridecalc.analysis import aeromaps, runs, simulation
from ridecalc.input.config import load_setup
from ridecalc.physics import car as carmod
from ridecalc.physics.dynamics import inputs as rhs_inputs
from ridecalc.physics.dynamics import rhs_one
from ridecalc.physics.inputs import drive

ROOT = Path(__file__).resolve().parents[1]
N_IVP = 3
CALM_S = 8.0  # s: 150 -> 210 kph, before the first of the benchmarked setups porpoises


def main() -> None:
    base = load_setup(ROOT / "configs/setup2_porpoising.yaml")
    grid = [carmod.with_static_heights(base, 14 + df, 35 + dr) for df in range(-4, 13, 2) for dr in range(-8, 25, 4)]
    one = aeromaps.batch([base])
    many = carmod.batch(grid, one.maps)
    trace = runs.speed_trace(base)
    drv = drive(trace, runs.road_spec(base), base.wheelbase_m, base.integration.step_s, trace.duration_s)
    simulation.run(one, drv, 0.005)  # compile (cached on disk after the first run)

    t0 = time.perf_counter()
    simulation.run(one, drv, 0.005)
    t_one = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulation.run(many, drv, 0.005)
    t_many = time.perf_counter() - t0
    steps = (drv.t.size - 1) // 2
    print(f"ridecalc RK4, 1 setup, 20 s at {drv.h * 1e3:g} ms ({steps} steps, {4 * steps} RHS): {t_one * 1e3:8.1f} ms")
    print(f"ridecalc RK4, {len(grid)} setups in one batch                        : {t_many:8.2f} s")

    print(f"kernel throughput: {len(grid) * steps / t_many / 1e6:.2f} M setup-steps/s on this machine's cores")

    car = many.arrays
    x0 = simulation.initial_state(many, drv.v[0] * 3.6, drv.z_front[0], drv.z_rear[0])
    x0 = simulation.settle(many, drv, x0)
    t_eval = np.arange(0, trace.duration_s, 0.005)
    ref = simulation.run(many, drv, 0.005, x0.copy())

    # two ways to hand scipy the inputs: held constant over each half step (what the RK4 kernel
    # sees at its stage times, but a step input to an adaptive solver, which then shrinks its
    # steps at every sample), or interpolated linearly (smooth, the fair comparison)
    def held(b):
        def f(t, x):
            i = min(int(t / (drv.h / 2)), drv.t.size - 1)
            dx, _ = rhs_one(car, b, x, rhs_inputs(drv.v[i], drv.a[i], drv.z_front[i], drv.z_rear[i],
                                                  drv.vz_front[i], drv.vz_rear[i]))
            return dx
        return f

    def smooth(b):
        def f(t, x):
            u = min(t / (drv.h / 2), drv.t.size - 1.000001)
            i = int(u)
            w = u - i

            def at(a):
                return a[i] + w * (a[i + 1] - a[i])

            dx, _ = rhs_one(car, b, x, rhs_inputs(at(drv.v), at(drv.a), at(drv.z_front), at(drv.z_rear),
                                                  at(drv.vz_front), at(drv.vz_rear)))
            return dx
        return f

    for name, make in (("held inputs", held), ("smooth inputs", smooth)):
        times, nfev, err = [], [], []
        for b in range(N_IVP):
            t0 = time.perf_counter()
            sol = solve_ivp(make(b), (0, trace.duration_s), x0[b], method="RK45", rtol=1e-6, atol=1e-9,
                            t_eval=t_eval)
            times.append(time.perf_counter() - t0)
            assert sol.success
            nfev.append(sol.nfev)
            road = np.interp(t_eval, drv.t, drv.z_front)
            rh = many.col("rh_static", 0)[b] + sol.y[0] + many.col("a")[b] * sol.y[1] - road
            calm = t_eval < CALM_S  # before any of these setups porpoises (growth amplifies differences)
            err.append(np.abs(rh - ref["frh"][b][: rh.size])[calm].max() * 1e3)
        per = float(np.mean(times))
        print(f"scipy solve_ivp (RK45, rtol 1e-6), {name:13s}: {per:6.2f} s per setup, "
              f"{np.mean(nfev):8.0f} RHS (RK4: {4 * steps}), max |FRH - RK4| {max(err):.4f} mm to {CALM_S:g} s; "
              f"{len(grid)} setups {per * len(grid):7.1f} s = {per * len(grid) / t_many:5.0f}x the batch")


if __name__ == "__main__":
    main()
