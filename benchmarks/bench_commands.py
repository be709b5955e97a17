"""Whole-process wall time of the commands an engineer types, median of 5 warm runs, and the first
sweep on an empty kernel cache (what a fresh install waits for once).

Run: python benchmarks/bench_commands.py
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SETUP = str(ROOT / "configs" / "setup2_porpoising.yaml")
COMMANDS = [["--version"], ["--help"], ["check", SETUP], ["solve", SETUP], ["stability", SETUP],
            ["sweep", SETUP, "--no-time-domain"], ["simulate", SETUP], ["sweep", SETUP]]
RUNS = 5


def wall(args, env) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ridecalc", *args], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    env = dict(os.environ)
    for args in COMMANDS:  # warm the cache
        wall(args, env)
    for args in COMMANDS:
        times = [wall(args, env) for _ in range(RUNS)]
        label = "ridecalc " + " ".join(a if a != SETUP else "configs/setup2_porpoising.yaml" for a in args)
        print(f"{label:62s} median {statistics.median(times):5.2f} s  (min {min(times):.2f}, max {max(times):.2f})")
    with tempfile.TemporaryDirectory() as cold:
        env_cold = dict(env, RIDECALC_CACHE_DIR=cold)
        env_cold.pop("NUMBA_CACHE_DIR", None)
        print(f"{'first sweep on an empty kernel cache':62s} {wall(['sweep', SETUP], env_cold):5.2f} s")


if __name__ == "__main__":
    main()
