"""Time-domain speed with the devices of #27: the kernel's setup-steps per second on a batch of 81
setups of #2 (its sweep's grid), 20 s ramp at the default 1 ms step, without devices, with
inerters (front and rear, at each spring), with a heave inerter and a heave damper, with a tuned
mass damper, with a rear inerter on a tabled motion ratio (its inertance read at each step; against
the same ratio without it), and with all of them; best of five rounds over the cases, in this process.

Run: python benchmarks/bench_devices.py [CASE ...]   (goal: every device case at least 70 % of the
plain one; the machine's own noise is +-15 % between runs, so compare within one run)
To compare the plain case with an older version, run the same script from that version's tree.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from ridecalc.analysis import aeromaps, runs, simulation
from ridecalc.input.config import load_setup
from ridecalc.physics import car as carmod
from ridecalc.physics.inputs import drive

ROOT = Path(__file__).resolve().parents[1]
ROUNDS = 5

CASES = {  # YAML on top of #2
    "none": "",
    "inerters front + rear": "suspension: {front: {inerter_kg: 60}, rear: {inerter_kg: 100}}",
    "heave inerter + heave damper": "suspension: {rear: {third_element: {spring_n_per_mm: 0, inerter_kg: 60, "
                                    "damper: {bump_n_s_per_mm: 5, rebound_n_s_per_mm: 5}}}}",
    "mass damper": "mass_damper: {mass_kg: 10, frequency_hz: 7, damping_ratio: 0.15, x_from_cg_m: 0.5}",
    "tabled rear ratio": "suspension: {rear: {motion_ratio: [[-20, 1.45], [0, 1.5], [40, 1.6]]}}",
    "tabled rear ratio + inerter": "suspension: {rear: {motion_ratio: [[-20, 1.45], [0, 1.5], [40, 1.6]], "
                                   "inerter_kg: 100}}",
    "all of them": "suspension: {front: {inerter_kg: 60}, rear: {inerter_kg: 100, third_element: "
                   "{spring_n_per_mm: 0, inerter_kg: 60}}}\n"
                   "mass_damper: {mass_kg: 10, frequency_hz: 7, damping_ratio: 0.15, x_from_cg_m: 0.5}",
}


def main() -> None:
    base = load_setup(ROOT / "configs/setup2_porpoising.yaml")
    trace = runs.speed_trace(base)
    drv = drive(trace, runs.road_spec(base), base.wheelbase_m, base.integration.step_s, trace.duration_s)
    steps = (drv.t.size - 1) // 2
    tmp = Path(tempfile.mkdtemp())
    chosen = sys.argv[1:] or list(CASES)
    batches = {}
    for name in chosen:  # every case built and compiled first
        path = tmp / f"case{len(batches)}.yaml"
        path.write_text(f"car: {ROOT / 'configs/setup2_porpoising.yaml'}\n{CASES[name]}\n")
        s = load_setup(path)
        grid = [carmod.with_static_heights(s, 14 + df, 35 + dr) for df in range(-4, 13, 2) for dr in range(-8, 25, 4)]
        batches[name] = aeromaps.batch(grid)
        simulation.run(carmod.batch(grid[:1], batches[name].maps), drv, 0.005)  # compile (kept on disk)
    best = {name: float("inf") for name in chosen}
    for _ in range(ROUNDS):  # round after round over the cases, so that the machine's drift hits them alike
        for name in chosen:
            t0 = time.perf_counter()
            simulation.run(batches[name], drv, 0.005)
            best[name] = min(best[name], time.perf_counter() - t0)
    for name in chosen:
        many = batches[name]
        rate = many.size * steps / best[name]
        plain = many.size * steps / best["none"] if "none" in best else None
        print(f"{name:30s} {many.model.n_states:2d} states  {best[name]:6.2f} s  {rate / 1e6:5.2f} M setup-steps/s"
              + (f"  {100 * rate / plain:5.1f} % of none" if plain else ""))

if __name__ == "__main__":
    main()
