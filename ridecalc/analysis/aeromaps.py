"""A setup's aero maps read and fitted: the one place a batch gets its maps from files (the input
layer reads them, :mod:`ridecalc.input.aerodata`; physics fits them, :func:`ridecalc.physics.car.fit_maps`)."""

from __future__ import annotations

from ridecalc.input import aerodata
from ridecalc.physics import car as carmod


def load(setup) -> carmod.Maps:
    """A half car's three maps, fitted, absolute, with its wings' deltas."""
    return carmod.fit_maps(setup, aerodata.half_car(setup.aero))


def batch(setups: list, maps: carmod.Maps | None = None) -> carmod.CarBatch:
    """Setups as one batch: half cars sharing the first one's maps (or ``maps``), quarter cars the
    first one's floor."""
    if isinstance(setups[0], carmod.QuarterCarSetup):
        return carmod.quarter_batch(setups, aerodata.floor(setups[0]))
    return carmod.batch(setups, maps or load(setups[0]))
