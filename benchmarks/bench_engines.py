"""A design study's points per second in this process and on a 2-worker local Dask cluster, and
a study's peak memory as it grows.

  quasi-static + stability  a rear-spring x front-height study with --no-time-domain
  time domain               the same study with the setup's 20 s ramp (one road per point)

Each engine runs the same chunks (``--chunk-size``); the cluster's workers are processes with
one thread each (numba's kernels still use both cores inside each). Memory: the whole command's
peak resident set size for growing --no-time-domain studies written to a CSV.

Run: python benchmarks/bench_engines.py   (needs pip install -e ".[cluster]")
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ridecalc.analysis import engines, study
from ridecalc.input.config import load_setup
from ridecalc.input.rule import Rule

ROOT = Path(__file__).resolve().parents[1]
S2 = ROOT / "configs/setup2_porpoising.yaml"


def points_per_s(eng, n_spring: int, n_front: int, time_domain: bool, chunk: int) -> tuple[float, float]:
    base = load_setup(S2)
    factors = [study.parse_vary(f"suspension.rear.spring_n_per_mm=100:{100 + 5 * (n_spring - 1)}:5"),
               study.parse_vary(f"static_ride_height_mm.front=10:{10 + 0.1 * (n_front - 1):.1f}:0.1")]
    points = study.design(factors)
    t = time.perf_counter()
    study.run(base, factors, points, Rule(ref_speeds_kph=(150.0, 250.0), top_speed_kph=290.0, balance_tolerance_pct=1.0, time_domain=time_domain), engine=eng,
              chunk_size=chunk, rh_tolerance_mm=0.0)
    dt = time.perf_counter() - t
    return len(points) / dt, dt


def peak_rss_mb(args: list[str]) -> float:
    code = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, capture_output=True); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code] + args, check=True, capture_output=True, text=True)
    return int(out.stdout.strip()) / 1024


def main() -> None:
    here = engines.InProcess()
    points_per_s(here, 4, 2, True, 8)  # warm: every kernel compiled and loaded
    cluster = engines.engine(workers=2)
    points_per_s(cluster, 4, 2, True, 4)  # the workers load their kernels
    print("study                      points  chunk   in-process pts/s (s)   2-worker dask pts/s (s)")
    for label, ns, nf, td, chunk in (("quasi-static + stability", 100, 20, False, 1000),
                                     ("quasi-static + stability", 100, 20, False, 250),
                                     ("quasi-static + stability", 100, 100, False, 1000),
                                     ("time domain (20 s ramp)", 16, 8, True, 64),
                                     ("time domain (20 s ramp)", 16, 8, True, 16)):
        a, ta = points_per_s(here, ns, nf, td, chunk)
        b, tb = points_per_s(cluster, ns, nf, td, chunk)
        print(f"{label:26s} {ns * nf:6d} {chunk:6d}   {a:10.1f} ({ta:6.1f})      {b:10.1f} ({tb:6.1f})")
    cluster.close()
    print("\npeak memory of `sweep --vary ... --no-time-domain -o study.csv` (whole process)")
    print("points   peak RSS [MB]")
    for nf in (25, 100, 200):
        args = ["ridecalc", "sweep", str(S2), "--vary", "suspension.rear.spring_n_per_mm=100:595:5", "--vary",
                f"static_ride_height_mm.front=10:{10 + 0.1 * (nf - 1):.1f}:0.1", "--no-time-domain", "-q",
                "-o", "/tmp/ridecalc_bench_study.csv"]
        print(f"{100 * nf:6d}   {peak_rss_mb(args):8.0f}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
