"""Write the bundled synthetic log ``configs/logs/synthetic_straightline.csv`` (a MoTeC-style CSV
export) from a known truth, for the README's worked calibration example and the calibration
benchmark. It is synthetic: the quasi-static model of setup #1 with CzS 4 % under the maps, a rear
spring of 450 N/mm instead of the sheet's 500, laser offsets of +1.5 mm (front) and -2.0 mm (rear)
and white noise of 0.3 mm, over a straight-line aero test (holds at 80-270 kph).

Run: python benchmarks/make_synthetic_log.py [--minutes M OUT.csv]   (M: repeat the test to about M
minutes, for the benchmark's 30-minute log)
"""

from __future__ import annotations

import sys
from pathlib import Path


import ridecalc
from ridecalc.analysis import calibration
from ridecalc.analysis.setups import with_values

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "configs/logs/synthetic_straightline.csv"
SETUP = ROOT / "configs/setup1_baseline.yaml"
TRUTH = {"aero.correlation.czs_scale": 0.96, "suspension.rear.spring_n_per_mm": 450.0}
OFFSETS_MM = (1.5, -2.0)


def write_motec(path: Path, ch: dict) -> None:
    meta = ['"Format","MoTeC CSV File",,,"Workbook","synthetic"', '"Venue","(synthetic: ridecalc model)"',
            '"Vehicle","GP2-like #1"', '"Comment","quasi-static model + offsets + 0.3 mm noise: NOT a real log"',
            '"Sample Rate","20.000","Hz"', f'"Duration","{ch["t_s"][-1]:.3f}","s"', "", ""]
    rows = ['"Time","Ground Speed","Ride Height Front","Ride Height Rear"', '"s","km/h","mm","mm"', "", ""]
    rows += [f'"{t:.3f}","{v:.3f}","{f:.3f}","{r:.3f}"' for t, v, f, r in
             zip(ch["t_s"], ch["speed_kph"], ch["frh_mm"], ch["rrh_mm"])]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("\n".join(meta + rows) + "\n")
    tmp.replace(path)


def main(argv: list[str]) -> None:
    base = ridecalc.load_setup(SETUP)
    truth = with_values(base, TRUTH, "truth")
    minutes, out = (float(argv[1]), Path(argv[2])) if argv[:1] == ["--minutes"] else (None, OUT)
    t, v = calibration.straight_line_speeds()
    if minutes is not None:
        t, v = calibration.straight_line_speeds(repeat=max(1, int(round(minutes * 60 / t[-1]))))
    ch = calibration.synthetic_run(truth, t, v, *OFFSETS_MM, noise_mm=0.3, seed=1)
    write_motec(out, ch)
    print(f"wrote {out}: {t.size} samples, {t[-1] / 60:.1f} min")


if __name__ == "__main__":
    main(sys.argv[1:])
