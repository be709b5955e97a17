"""How each stage of the sweep grows with the number of setups and the length of the ramp, and the
post-processing of 10,000 setups (trend + detection + driver metrics).

Stages, timed in-process after a warm-up (kernels compiled and cached):
  quasi-static  the solve at the reference speeds and the top speed
  stability     equilibria and Jacobians 0-320 kph in 5 kph steps, eigenvalues
  integration   the time-domain kernel (one road)
  post          the quasi-static trend under the run and the verdicts (band-pass, cycles, Wk)

Run: python benchmarks/bench_scaling.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ridecalc.analysis import aeromaps, runs, simulation
from ridecalc.analysis import ride_height_sweep as sweep
from ridecalc.input.config import load_setup
from ridecalc.physics import car as carmod
from ridecalc.physics import inputs

ROOT = Path(__file__).resolve().parents[1]


def grid(base, n_side: int):
    f = np.linspace(-4, 12, n_side)
    r = np.linspace(-8, 24, n_side)
    return [carmod.with_static_heights(base, 14 + a, 35 + b) for a in f for b in r]


def stages(base, setups, ramp_s: float) -> dict:
    maps = aeromaps.load(base)
    out = {}
    t = time.perf_counter()
    b, res = runs.solve(setups, [150.0, 250.0, 290.0], maps)
    out["quasi-static"] = time.perf_counter() - t
    t = time.perf_counter()
    runs.stability_of(setups, sweep.stability_speeds(290.0, 10.0), maps, bottoming_ends=True)
    out["stability"] = time.perf_counter() - t
    trace = inputs.ramp(150.0, 300.0, ramp_s)
    drv = inputs.drive(trace, runs.road_spec(base), base.wheelbase_m, base.integration.step_s, ramp_s)
    t = time.perf_counter()
    sim = simulation.run(b, drv, base.integration.output_step_s)
    out["integration"] = time.perf_counter() - t
    t = time.perf_counter()
    trend = runs._trend(b, sim)
    m = np.arange(len(setups))
    runs._detect(sim, b, setups, m, trend[:, :3], sim.speed_kph, False)
    out["post"] = time.perf_counter() - t
    return out


def main() -> None:
    base = load_setup(ROOT / "configs/setup2_porpoising.yaml")
    stages(base, grid(base, 3), 2.0)  # warm-up, and the parallel quasi-static solve of big batches
    runs.solve(grid(base, 12), np.arange(0.0, 320.0, 2.0))
    print("setups  ramp_s  quasi-static  stability  integration    post   (s; M setup-steps/s)")
    for n_side, ramp in ((3, 20.0), (9, 20.0), (18, 20.0), (33, 20.0), (9, 10.0), (9, 40.0)):
        setups = grid(base, n_side)
        st = stages(base, setups, ramp)
        steps = len(setups) * ramp / base.integration.step_s
        print(f"{len(setups):6d}  {ramp:6.0f}  {st['quasi-static']:12.3f}  {st['stability']:9.3f}  "
              f"{st['integration']:11.3f}  {st['post']:6.3f}   ({steps / st['integration'] / 1e6:.2f})")
    # post-processing of 10,000 setups, in chunks of 1,000 as a study would stream them
    setups = grid(base, 32)[:1000]
    maps = aeromaps.load(base)
    b = carmod.batch(setups, maps)
    trace = runs.speed_trace(base)
    drv = inputs.drive(trace, runs.road_spec(base), base.wheelbase_m, base.integration.step_s, trace.duration_s)
    sim = simulation.run(b, drv, base.integration.output_step_s)
    t = time.perf_counter()
    for _ in range(10):
        trend = runs._trend(b, sim)
        runs._detect(sim, b, setups, np.arange(len(setups)), trend[:, :3], sim.speed_kph, False)
    print(f"post-processing of 10,000 setups (10 chunks of 1,000, 20 s ramps): {time.perf_counter() - t:.2f} s")


if __name__ == "__main__":
    main()
