"""Whole-process wall time of the commands an engineer types, median of 5 warm runs, each in its
own process and handed to a running `ridecalc serve` (alternating, so that the machine's noise
hits both alike), and the first sweep on an empty kernel cache (what a fresh install waits for once).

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


def start_server(env) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "ridecalc", "serve", "--idle-minutes", "10"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    proc.stderr.readline()  # "ridecalc server ready ..."
    return proc


def main() -> None:
    alone = dict(os.environ, RIDECALC_NO_SERVER="1")
    served = {k: v for k, v in os.environ.items() if k != "RIDECALC_NO_SERVER"}
    for args in COMMANDS:  # warm the cache
        wall(args, alone)
    server = start_server(served)
    try:
        print(f"{'ridecalc ...':34s} {'own process':>16s}  {'with serve':>16s}")
        for args in COMMANDS:
            times = [(wall(args, alone), wall(args, served)) for _ in range(RUNS)]
            a, b = ([t[k] for t in times] for k in (0, 1))
            label = " ".join(x if x != SETUP else "#2" for x in args)
            print(f"{label:34s} {statistics.median(a):5.2f} ({min(a):.2f}-{max(a):.2f})"
                  f"  {statistics.median(b):5.2f} ({min(b):.2f}-{max(b):.2f})")
        print("(s: median of 5, fastest-slowest; #2 = configs/setup2_porpoising.yaml)")
    finally:
        server.terminate()
        server.wait()
    env = alone
    with tempfile.TemporaryDirectory() as cold:
        env_cold = dict(env, RIDECALC_CACHE_DIR=cold)
        env_cold.pop("NUMBA_CACHE_DIR", None)
        print(f"{'first sweep on an empty kernel cache':34s} {wall(['sweep', SETUP], env_cold):5.2f} s")


if __name__ == "__main__":
    main()
