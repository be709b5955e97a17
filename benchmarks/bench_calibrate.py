"""A quasi-static calibration of four keys (CzS scale, rear spring, both laser offsets) on a
30-minute synthetic log at 20 Hz (the straight-line test of make_synthetic_log.py repeated): the
whole command in its own process, and the calibration alone in this one. Goal: 10 s.

Run: python benchmarks/bench_calibrate.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ridecalc

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import make_synthetic_log as mk  # noqa: E402

FIT = [*mk.TRUTH, "log.frh_offset_mm", "log.rrh_offset_mm"]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "stint.csv"
        mk.main(["--minutes", "30", str(log)])
        setup = Path(tmp) / "logged.yaml"
        setup.write_text(f"car: {mk.SETUP}\nname: 30 min\nmanoeuvre: {{type: log, file: {log}, speed: Ground Speed, "
                         "frh: Ride Height Front, rrh: Ride Height Rear}\n")
        s = ridecalc.load_setup(setup)
        ridecalc.calibrate(s, fit=FIT[:1])  # kernels loaded
        t = time.perf_counter()
        r = ridecalc.calibrate(s, fit=FIT)
        dt = time.perf_counter() - t
        c = r.data
        print(f"in this process: {dt:.2f} s for {c.speed_kph.size} samples ({int(c.used.sum())} used), "
              f"{c.cost_evaluations} evaluations, {len(c.fitted)} keys")
        for k in FIT:
            true = mk.TRUTH.get(k, mk.OFFSETS_MM[0] if "frh" in k else mk.OFFSETS_MM[1])
            print(f"  {k}: {c.value[k]:.5g} +- {c.ci95[k]:.2g} (truth {true:g})")
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "ridecalc", "-q", "calibrate", str(setup),
                        *[a for f in FIT for a in ("--fit", f)]], check=True, capture_output=True,
                       env=os.environ | {"RIDECALC_NO_SERVER": "1"})
        print(f"the command in its own process: {time.perf_counter() - t:.2f} s")


if __name__ == "__main__":
    main()
