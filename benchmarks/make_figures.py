"""The README's pictures, each from the command the README names (run from the repository root):

  benchmarks/figures/optimise_convergence.png   ridecalc optimise ... --objective laptime --plot
  benchmarks/figures/calibration.png            ridecalc calibrate configs/setup1_logged.yaml ... --plot
  benchmarks/figures/lap_setup2.png             ridecalc lap configs/setup2_porpoising.yaml --plot

Run: python benchmarks/make_figures.py
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "figures"
FIGURES = {
    "optimise_convergence.png": ["optimise", "configs/setup2_porpoising.yaml",
                                 "--vary", "static_ride_height_mm.front=10:30:1",
                                 "--vary", "static_ride_height_mm.rear=27:60:1",
                                 "--vary", "suspension.rear.spring_n_per_mm=400:800:50",
                                 "--vary", "suspension.front.spring_n_per_mm=500,600,700,850,1000",
                                 "--objective", "laptime"],
    "calibration.png": ["calibrate", "configs/setup1_logged.yaml", "--fit", "aero.correlation.czs_scale",
                        "--fit", "suspension.rear.spring_n_per_mm", "--fit", "log.frh_offset_mm",
                        "--fit", "log.rrh_offset_mm"],
    "lap_setup2.png": ["lap", "configs/setup2_porpoising.yaml"],
}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, args in FIGURES.items():
        subprocess.run([sys.executable, "-m", "ridecalc", "-q", *args, "--plot", str(OUT / name)], cwd=ROOT,
                       check=True, stdout=subprocess.DEVNULL, env=os.environ | {"RIDECALC_NO_SERVER": "1"})
        print(f"wrote {OUT / name}")


if __name__ == "__main__":
    main()
