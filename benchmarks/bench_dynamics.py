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

from ridecalc import car as carmod
from ridecalc import quasistatic as qs
from ridecalc import runs, simulation
from ridecalc.aero import NO_FLOOR
from ridecalc.config import load_setup
from ridecalc.dynamics import rhs_one
from ridecalc.inputs import drive

ROOT = Path(__file__).resolve().parents[1]
N_IVP = 3


def main() -> None:
    base = load_setup(ROOT / "configs/setup2_porpoising.yaml")
    grid = [carmod.with_static_heights(base, 14 + df, 35 + dr) for df in range(-4, 13, 2) for dr in range(-8, 25, 4)]
    one = carmod.batch([base])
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

    s0, s1, s2 = qs.surfaces(many)
    fl = NO_FLOOR
    x0 = simulation.initial_state(many, drv.v[0] * 3.6, drv.z_front[0], drv.z_rear[0])
    t_ivp = []
    for b in range(N_IVP):
        def f(t, x, b=b):
            i = min(int(t / (drv.h / 2)), drv.t.size - 1)
            dx, _ = rhs_one(0, many.p, b, many.dtab, s0, s1, s2, fl[0], fl[1], x, drv.v[i], drv.a[i],
                            drv.z_front[i], drv.z_rear[i], drv.vz_front[i], drv.vz_rear[i])
            return dx
        t0 = time.perf_counter()
        sol = solve_ivp(f, (0, trace.duration_s), x0[b], method="RK45", rtol=1e-6, atol=1e-9,
                        t_eval=np.arange(0, trace.duration_s, 0.005))
        t_ivp.append(time.perf_counter() - t0)
        assert sol.success
    per = float(np.mean(t_ivp))
    print(f"scipy solve_ivp (RK45, rtol 1e-6) per setup, mean of {N_IVP}            : {per:8.2f} s")
    print(f"solve_ivp for {len(grid)} setups (scaled from {N_IVP})                    : {per * len(grid):8.1f} s")
    print(f"speed-up of the batch over solve_ivp per setup                 : {per * len(grid) / t_many:8.0f}x")


if __name__ == "__main__":
    main()
