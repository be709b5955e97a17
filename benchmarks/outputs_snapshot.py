"""Every command's output on the bundled setups, written to a folder, so that two trees can be
compared file by file (``diff -r``): a refactoring must leave them byte-identical.

    python benchmarks/outputs_snapshot.py /tmp/before        # in one tree
    python benchmarks/outputs_snapshot.py /tmp/after         # in the other
    diff -r /tmp/before /tmp/after
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
C = "configs"
RUNS = {
    "solve_s1.csv": ["solve", f"{C}/setup1_baseline.yaml", "-f", "csv"],
    "solve_s2.csv": ["solve", f"{C}/setup2_porpoising.yaml", "-f", "csv"],
    "solve_quarter.csv": ["solve", f"{C}/quarter_dynamic.yaml", "-f", "csv"],
    "stability_s2.csv": ["stability", f"{C}/setup2_porpoising.yaml", "-f", "csv"],
    "stability_devices.json": ["stability", f"{C}/setup2_mass_damper.yaml", "-f", "json"],
    "stability_quarter.csv": ["stability", f"{C}/quarter_dynamic.yaml", "-f", "csv"],
    "simulate_s2.json": ["simulate", f"{C}/setup2_porpoising.yaml", "-f", "json", "-o", "{out}/trace_s2.csv"],
    "simulate_quarter.json": ["simulate", f"{C}/quarter_stall_kerb.yaml", "-f", "json"],
    "sweep_s2.csv": ["sweep", f"{C}/setup2_porpoising.yaml", "-f", "csv"],
    "sweep_s2.json": ["sweep", f"{C}/setup2_porpoising.yaml", "-f", "json", "--no-time-domain"],
    "sweep_quarter.json": ["sweep", f"{C}/quarter_dynamic.yaml", "-f", "json"],
    "study_s2.json": ["sweep", f"{C}/setup2_porpoising.yaml", "--vary", "suspension.rear.spring_n_per_mm=300:700:100",
                      "--vary", "static_ride_height_mm.front=14,18", "--no-time-domain", "-f", "json"],
    "lap_s2.json": ["lap", f"{C}/setup2_porpoising.yaml", "-f", "json"],
    "optimise_s2.json": ["optimise", f"{C}/setup2_porpoising.yaml", "--vary", "static_ride_height_mm.front=14:24:1",
                         "--vary", "suspension.rear.spring_n_per_mm=400,500,600,700,800", "--budget", "60",
                         "-f", "json"],
    "calibrate_s1.json": ["calibrate", f"{C}/setup1_logged.yaml", "--fit", "aero.correlation.czs_scale", "--fit",
                          "suspension.rear.spring_n_per_mm", "--fit", "log.frh_offset_mm", "--fit",
                          "log.rrh_offset_mm", "-f", "json"],
    "target_s2.json": ["target", f"{C}/setup2_porpoising.yaml", "--at", "250", "--frh", "12", "--rrh", "34",
                       "-f", "json"],
    "compare.json": ["compare", f"{C}/setup1_baseline.yaml", f"{C}/setup2_porpoising.yaml", "-f", "json"],
    "check_s2.json": ["check", f"{C}/setup2_porpoising.yaml", "-f", "json"],
    "map_s2.json": ["map", f"{C}/setup2_porpoising.yaml", "-f", "json", "--at", "10,30"],
    "report_s2.html": ["report", f"{C}/setup2_porpoising.yaml", "--no-time-domain", "-o", "{out}/report_s2.html"],
}


def main() -> int:
    out = Path(sys.argv[1]).resolve()
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, COLUMNS="120", NO_COLOR="1", RIDECALC_NO_SERVER="1")
    for name, args in RUNS.items():
        argv = [a.replace("{out}", str(out)) for a in args]
        p = subprocess.run([sys.executable, "-m", "ridecalc", *argv], cwd=ROOT, env=env, capture_output=True,
                           text=True)
        if not any("{out}/" + name == a for a in args):
            (out / name).write_text(p.stdout)
        (out / (name + ".stderr")).write_text(f"exit {p.returncode}\n" + p.stderr)
        print(f"{name}: exit {p.returncode}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
