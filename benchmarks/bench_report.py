"""``ridecalc report`` of #2 (solve, stability, the time domain, the sweep and the lap, every picture
as SVG) in its own process, warm (the kernels compiled already), three runs. Goal: 15 s.

Run: python benchmarks/bench_report.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    env = os.environ | {"RIDECALC_NO_SERVER": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "debrief.html"
        cmd = [sys.executable, "-m", "ridecalc", "-q", "report", str(ROOT / "configs/setup2_porpoising.yaml"), "-o",
               str(out)]
        subprocess.run(cmd, check=True, env=env)  # warm
        times = []
        for _ in range(3):
            t = time.perf_counter()
            subprocess.run(cmd, check=True, env=env)
            times.append(time.perf_counter() - t)
        print(f"report of #2: {min(times):.1f}-{max(times):.1f} s warm in its own process; "
              f"{out.stat().st_size / 1024:.0f} KB")


if __name__ == "__main__":
    main()
