"""The default sweep (81 setups, 20 s ramp each, with stability) wall time, against running the
same points one by one through the single-setup path (as `simulate` and `stability` would).

Run: python benchmarks/bench_sweep.py
"""

from __future__ import annotations

import time
from pathlib import Path


from ridecalc.physics import car as carmod
from ridecalc.analysis import ride_height_sweep as sweep
from ridecalc.analysis import runs
from ridecalc.input.config import load_setup
from ridecalc.input.rule import Rule

ROOT = Path(__file__).resolve().parents[1]
N_ALONE = 6


def main() -> None:
    base = load_setup(ROOT / "configs/setup2_porpoising.yaml")
    cfg = base.sweep
    grid = sweep.Grid(sweep.axis(cfg.front_mm, "front"), sweep.axis(cfg.rear_mm, "rear"))
    t0 = time.perf_counter()
    sweep.run(base, grid, Rule())
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = sweep.run(base, grid, Rule())
    wall = time.perf_counter() - t0
    n = res.frh_mm.size
    print(f"default sweep, {n} setups, time domain + stability, first run in this process: {first:6.2f} s")
    print(f"default sweep, {n} setups, time domain + stability, warm                     : {wall:6.2f} s")

    speeds = sweep.stability_speeds(base.top_speed_kph, 10.0)
    t0 = time.perf_counter()
    for i in range(N_ALONE):
        s = carmod.with_static_heights(base, float(res.frh_mm[i]), float(res.rrh_mm[i]))
        runs.simulate([s], seeds=1)  # the grid runs on one road (the candidates on more)
        runs.stability_of([s], speeds, bottoming_ends=True)
    per = (time.perf_counter() - t0) / N_ALONE
    print(f"one point at a time (simulate + stability), mean of {N_ALONE}: {per:6.3f} s -> {n} points: {per * n:6.1f} s")
    print(f"batch speed-up: {per * n / wall:.1f}x")


if __name__ == "__main__":
    main()
