"""``ridecalc optimise`` against brute force, and its speed.

  two keys    static FRH x RRH of #2 in 1 mm steps: the sweep's exhaustive grid (same rule, no time
              domain) against the optimiser over several seeds: same pick? how many evaluations?
  four keys   + rear and front spring (25 N/mm steps): the best of a same-budget Latin-hypercube
              study against the optimiser's pick (downforce at 250 kph), several seeds
  six keys    + both bump-stop gaps (0.5 mm steps), the stability constraint in the search and the
              final checks (time domain, +-1 mm neighbours, scenarios, five road seeds) on the
              finalists: wall time of the command in its own process, alone and with --workers 2,
              and its peak memory at two budgets

Run: python benchmarks/bench_optimise.py   (--workers needs pip install -e ".[cluster]")
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import ridecalc

ROOT = Path(__file__).resolve().parents[1]
S2 = ROOT / "configs/setup2_porpoising.yaml"
HEIGHTS = {"static_ride_height_mm.front": (10, 30, 1), "static_ride_height_mm.rear": (27, 60, 1)}
FOUR = HEIGHTS | {"suspension.rear.spring_n_per_mm": (300, 800, 25), "suspension.front.spring_n_per_mm": (500, 1000, 25)}
SIX = ["static_ride_height_mm.front=10:30:1", "static_ride_height_mm.rear=27:60:1",
       "suspension.rear.spring_n_per_mm=300:800:25", "suspension.front.spring_n_per_mm=500:1000:25",
       "suspension.front.bump_stop.gap_mm=1:6:0.5", "suspension.rear.bump_stop.gap_mm=2:8:0.5"]


def two_keys(s, seeds: int = 8, budget: int = 200) -> None:
    t = time.perf_counter()
    g = ridecalc.sweep(s, front_mm=HEIGHTS["static_ride_height_mm.front"],
                       rear_mm=HEIGHTS["static_ride_height_mm.rear"], absolute=True, time_domain=False).data
    dt = time.perf_counter() - t
    k = g.ref_kph.index(g.decision_kph)
    print(f"two keys: the grid's {g.frh_mm.size} points in {dt:.1f} s pick FRH {g.frh_mm[g.best]:g}, RRH "
          f"{g.rrh_mm[g.best]:g} mm ({g.downforce_n[g.best, k]:.0f} N at {g.decision_kph:g} kph)")
    same = []
    for seed in range(seeds):
        t = time.perf_counter()
        o = ridecalc.optimise(s, HEIGHTS, budget=budget, seed=seed, time_domain=False).data
        dt = time.perf_counter() - t
        pick = tuple(float(v) for v in o.values(o.best)) if o.best >= 0 else None
        same.append(pick == (g.frh_mm[g.best], g.rrh_mm[g.best]))
        print(f"  seed {seed}: {o.evaluations:4d} evaluations, {dt:4.1f} s, pick {pick}, "
              f"{o.final.downforce_n[o.best, k]:.0f} N{'' if same[-1] else '  (not the grid pick)'}")
    print(f"  the grid's pick found by {sum(same)} of {seeds} seeds")


def four_keys(s, seeds: int = 6, budget: int = 400) -> None:
    print(f"four keys, budget {budget}: downforce at the pick [N]")
    wins = 0
    for seed in range(seeds):
        t = time.perf_counter()
        lhs = ridecalc.sweep(s, vary=FOUR, samples=budget, design="lhs", design_seed=seed, time_domain=False).data
        t_lhs = time.perf_counter() - t
        k = lhs.ref_kph.index(lhs.decision_kph)
        a = lhs.downforce_n[lhs.best, k] if lhs.best >= 0 else float("nan")
        t = time.perf_counter()
        o = ridecalc.optimise(s, FOUR, budget=budget, seed=seed, time_domain=False).data
        t_opt = time.perf_counter() - t
        b = o.final.downforce_n[o.best, k] if o.best >= 0 else float("nan")
        wins += b > a
        print(f"  seed {seed}: LHS {a:.0f} ({t_lhs:.1f} s), optimiser {b:.0f} ({t_opt:.1f} s, {o.evaluations} "
              f"evaluations) at {', '.join(f'{v:g}' for v in o.values(o.best))}")
    print(f"  the optimiser beats the LHS study with {wins} of {seeds} seeds")


def command(args: list[str]) -> tuple[float, float]:
    """Wall time [s] and peak RSS [MB] of a ridecalc command in its own process."""
    code = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
            "subprocess.run([sys.executable, '-m', 'ridecalc'] + sys.argv[1:], check=True, capture_output=True); "
            "print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True, text=True,
                         env=os.environ | {"RIDECALC_NO_SERVER": "1"})
    dt, kb = out.stdout.split()
    return float(dt), int(kb) / 1024


def six_keys() -> None:
    base = ["optimise", str(S2), *[a for v in SIX for a in ("--vary", v)], "--seed", "0", "-q"]
    for budget in (500, 2000):
        dt, mb = command(base + ["--budget", str(budget)])
        print(f"six keys, budget {budget}, one process: {dt:.1f} s, peak RSS {mb:.0f} MB")
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("six keys --workers 2: skipped (pip install -e '.[cluster]')")
        return
    for budget in (2000, 8000):
        alone, _ = command(base + ["--budget", str(budget)])
        dt, _ = command(base + ["--budget", str(budget), "--workers", "2"])
        print(f"six keys, budget {budget}: one process {alone:.1f} s, --workers 2 {dt:.1f} s")


def main() -> None:
    s = ridecalc.load_setup(S2)
    ridecalc.optimise(s, HEIGHTS, budget=20, time_domain=False)  # the kernels compiled or loaded
    two_keys(s)
    four_keys(s)
    six_keys()


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
