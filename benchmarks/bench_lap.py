"""Lap time speed: one quasi-static lap of Sakhir (the point mass on the setup's aero), and the
four bundled setups of the paper's Table 1 with porpoising's cost (time domain along each lap,
iterated). Run: python benchmarks/bench_lap.py
"""

from __future__ import annotations

import time
from pathlib import Path

from ridecalc.analysis import lap_time
from ridecalc.analysis import point_mass_lap as lapmod
from ridecalc.input.config import load_setup

ROOT = Path(__file__).resolve().parents[1]
SETUPS = ["setup1_baseline", "setup2_porpoising", "setup3_raised_5_10", "setup4_raised_10_20"]


def main() -> None:
    s = load_setup(ROOT / "configs" / f"{SETUPS[0]}.yaml")
    track = lap_time.track_of(s)
    car = lap_time.lap_car(s)
    lapmod.lap(track, car)  # compile (cached on disk after the first run)
    n = 50
    t0 = time.perf_counter()
    for _ in range(n):
        lapmod.lap(track, car)
    print(f"one quasi-static lap of {track.length_m:.0f} m ({track.s_m.size} points): "
          f"{(time.perf_counter() - t0) / n * 1e3:.2f} ms")
    t0 = time.perf_counter()
    setups = [load_setup(ROOT / "configs" / f"{n}.yaml") for n in SETUPS]
    t1 = time.perf_counter()
    out = [lap_time.lap_of(x, track) for x in setups]
    t2 = time.perf_counter()
    print(f"the four Table 1 setups with porpoising's cost: {t2 - t1:.2f} s (loading {t1 - t0:.2f} s)")
    for name, o in zip(SETUPS, out):
        print(f"  {name:22s} {lapmod.format_lap_time(o.lap.lap_time_s)}  ({o.iterations} iterations, "
              f"{o.time_lost_s:+.3f} s in the time domain)")
    step_study(setups)


STEPS_M = (4.0, 2.0, 1.0, 0.5, 0.25)


def step_study(setups) -> None:
    """The quasi-static lap of each setup at each step of the track's points (lap.step_m)."""
    from ridecalc.input.mapfile import read_track

    _, x, y = read_track(setups[0].lap.track.file)
    print("step study, quasi-static lap [s] at lap.step_m = " + " / ".join(f"{d:g}" for d in STEPS_M) + " m:")
    for name, s in zip(SETUPS, setups):
        c = lap_time.lap_car(s)
        t = [lapmod.lap(lapmod.track_from_xy(x, y, step_m=d), c).lap_time_s for d in STEPS_M]
        t0 = time.perf_counter()
        lapmod.lap(lapmod.track_from_xy(x, y, step_m=2.0), c)
        ms = (time.perf_counter() - t0) * 1e3
        print(f"  {name:22s} " + " / ".join(f"{v:.3f}" for v in t) + f"   (largest gap to 0.25 m: "
              f"{max(abs(v - t[-1]) for v in t[1:]):.3f} s from 2 m on; track and lap at 2 m {ms:.0f} ms)")


if __name__ == "__main__":
    main()
