"""Scenarios: named sets of key overrides a setup carries (``scenarios:``), such as the fuel load
at the start and the end of a stint or a worn plank, in which the sweep's pick must still qualify
and in which any command can run (``--scenario NAME``).

A scenario's keys are dotted (``mass.total_kg: 790``) or nested (``static_ride_height_mm: {front:
-1.5}``). A value replaces the setup's, except that the static ride heights are changes (plank or
tyre wear lowers the car by so much) and any key may be given as a change with ``{delta: X}``
(:func:`ridecalc.input.keys.scenario_changes`); the setup in a scenario is validated as a file
would be (:func:`ridecalc.analysis.setups.in_scenario`).
"""

from __future__ import annotations

from ridecalc.analysis.setups import in_scenario


def apply(setup, name: str):
    """``setup`` in scenario ``name``, validated like a file (its own scenarios kept)."""
    return in_scenario(setup, name)


def all_of(setup) -> list:
    """The setup in each of its scenarios, in their order."""
    return [in_scenario(setup, n) for n in setup.scenarios]
