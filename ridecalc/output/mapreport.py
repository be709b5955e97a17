"""``ridecalc map`` and ``ridecalc check`` as reports: an aero or floor map's rows, a setup's
fitted maps on a grid, the resolved configuration (the figures from
:mod:`ridecalc.analysis.mapinfo`)."""

from __future__ import annotations

from ridecalc.analysis import mapinfo
from ridecalc.output.report import AS_GIVEN, SIGNIFICANT_4, Report

COLUMNS = ["map", "item", "value", "note"]


def maps_report(title: str, fits, points, meta: dict) -> Report:
    """Fitted maps (``mapinfo.fitted_setup`` or ``fitted_file``) as one report."""
    rows, notes, missing = mapinfo.map_rows(fits, points)
    return Report(title, COLUMNS, rows, notes, dict(meta, missing=missing))


def floor_report(path, points) -> Report:
    """A quarter car's floor map: its range, peak, the slopes either side of it, values at points."""
    return Report(f"{path}: floor map", COLUMNS, mapinfo.floor_rows(path, points), [], {"file": str(path)})


def export_grid(setup) -> Report:
    """A half car's fitted maps on a 1 mm grid, as a tidy CSV that ridecalc reads back."""
    cols = mapinfo.grid(setup)
    return Report(f"{setup.name}: fitted maps on a {mapinfo.EXPORT_STEP_MM:g} mm grid", list(cols),
                  [list(r) for r in zip(*cols.values())])


def check_report(setup) -> tuple[Report, list[str]]:
    """The resolved configuration the run will use, key by key, plus what follows from it at rest."""
    rows, warnings = mapinfo.resolved(setup)
    digits = {r[0]: SIGNIFICANT_4 if r[0].startswith("derived.") else AS_GIVEN for r in rows}
    return Report(f"{setup.name}: resolved configuration", ["key", "value"], rows, [], {"setup": setup.name},
                  digits=digits), warnings
