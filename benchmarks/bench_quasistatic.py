"""Quasi-static throughput: speed points per second, one setup and 81 setups at once, against
scipy's fsolve per point (same residual, same elements) in the same process.

Run: python benchmarks/bench_quasistatic.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.optimize import fsolve

from ridecalc.analysis import aeromaps
from ridecalc.analysis import quasistatic as qs
from ridecalc.input.config import load_setup
from ridecalc.physics import car as carmod

ROOT = Path(__file__).resolve().parents[1]


def best_of(fn, n=5):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    base = load_setup(ROOT / "configs/setup2_porpoising.yaml")
    speeds = np.arange(0, 291, 10.0)
    single = aeromaps.batch([base])
    grid = [carmod.with_static_heights(base, 14 + df, 35 + dr) for df in range(-4, 13, 2) for dr in range(-8, 25, 4)]
    many = carmod.batch(grid, single.maps)
    qs.solve(single, speeds)  # compile (cached on disk after the first run)

    t1 = best_of(lambda: qs.solve(single, speeds))
    t81 = best_of(lambda: qs.solve(many, speeds))
    n1, n81 = speeds.size, speeds.size * len(grid)
    print(f"ridecalc, 1 setup x {speeds.size} speeds : {t1 * 1e3:8.2f} ms  -> {n1 / t1:12,.0f} points/s")
    print(f"ridecalc, {len(grid)} setups x {speeds.size} speeds: {t81 * 1e3:8.2f} ms  -> {n81 / t81:12,.0f} points/s")

    # the straightforward alternative: fsolve per speed point on the same two residuals
    from ridecalc.analysis.quasistatic import _state

    car = single.arrays
    aer = np.empty(12)
    out = np.empty(qs.NC)

    def residual(w, v):
        g0, g1, *_ = _state(car, 0, w[0], w[1], v, aer, out)
        return [g0, g1]

    def run_fsolve():
        w = np.array([single.col("w_static", 0)[0], single.col("w_static", 1)[0]])
        for v in speeds / 3.6:
            w = fsolve(residual, w, args=(v,), xtol=1e-12)
        return w

    tf = best_of(run_fsolve, 3)
    print(f"scipy fsolve per point, 1 setup      : {tf * 1e3:8.2f} ms  -> {n1 / tf:12,.0f} points/s")
    print(f"speed-up of the 81-setup batch over fsolve per point: {(n81 / t81) / (n1 / tf):.0f}x")


if __name__ == "__main__":
    main()
