"""Compiling the time-domain (and lap) kernels in a second process while a first command compiles the rest.

On an empty kernel cache a time-domain command compiles, one after the other, the quasi-static
solver, the linearisation and then the integrator and the detection kernels; numba compiles on
one core. ``python -m ridecalc.analysis.precompile`` calls the integrator, the start's settling and
the detection kernels with zero runs (the signatures a real run uses, nothing computed), so that
numba compiles and caches them on the other core; the command finds them in the cache when it gets
there (the cache files are written whole, so the command never reads a half-written one; if it
gets there first it compiles them itself, as it would without this).
"""

from __future__ import annotations

import numpy as np


def time_domain_kernels() -> None:
    """Compile (or load) every kernel a half-car time-domain run calls, with zero runs."""
    from ridecalc import examples
    from ridecalc.analysis import aeromaps, porpoising, runs, simulation
    from ridecalc.analysis.setups import load_setup
    from ridecalc.physics.dynamics import NO, DriveArrays, integrate
    from ridecalc.physics.models import HALF

    setup = load_setup(examples.source()["configs"] / "setup2_porpoising.yaml")
    batch = aeromaps.batch([setup])
    none = np.zeros(0, np.int64)
    drive = DriveArrays(*(np.zeros((1, 3)) for _ in DriveArrays._fields))
    integrate(batch.arrays, drive, np.zeros((0, HALF.n_states)), 1e-3, none, none, 1, np.zeros((0, NO, 1)))
    simulation.settle_runs(batch.arrays, none, np.zeros((0, 6)), none, HALF.n_positions, 1e-9,
                           np.zeros((0, HALF.n_states)))
    runs._lerp(np.zeros((0, 4, 2)), none, none, np.zeros(0))
    porpoising._sosfilt_rows(np.zeros((1, 6)), np.zeros((0, 0)), np.zeros((0, 0)))
    porpoising._upward_crossings(np.zeros(0), 0.0)
    porpoising._cycle_extremes(*(np.zeros(1) for _ in range(4)), np.zeros(1, np.int64))
    porpoising._max_running_mean(np.zeros((0, 1)), 1)


def lap_kernels() -> None:
    """Compile (or load) the point-mass lap's kernels on a 16-point straight (a sweep laps its pick)."""
    from ridecalc.analysis import point_mass_lap as lapmod

    v = np.linspace(0.0, 120.0, 5)
    car = lapmod.LapCar(700.0, 4e5, 0.9, 1.5, 0.1, 4.0, 0.015, v, 0.5 * v ** 2, 0.3 * v ** 2)
    lapmod.lap(lapmod.Track(np.arange(16.0), np.zeros(16), 16.0, (16.0,)), car)


if __name__ == "__main__":
    time_domain_kernels()
    lap_kernels()
