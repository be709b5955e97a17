"""A setup's aero maps as data: the files its ``aero`` section names, read (the fits are physics').

A half car's CzS, CdS and balance come from one map file each (a grid, a tidy file, a run list in
its own column names), from a run list of front and rear coefficients per run (``aero.axles``:
CzS = (front + rear) x area, balance = front / (front + rear)) or from a ``.aer`` file's force
tables. Each quantity comes with the map reference that says how its values are given (None: in
absolute units already). A quarter car's floor is one curve (``rh_mm, czs_m2``).
"""

from __future__ import annotations

from ridecalc.errors import InputError
from ridecalc.input.mapfile import MapData, read_aer, read_floor_map, read_map, read_run_list

QUANTITIES = ("czs", "cds", "balance")
COLUMN = {"czs": "czs_m2", "cds": "cds_m2", "balance": "balance_front"}


def half_car(a) -> dict:
    """``quantity -> (MapData, reference)`` of a half car's aero section ``a`` (the reference None
    where the values are absolute already), with ``where``: the key that named each file."""
    given = _axles(a) if a.axles is not None else _aer(a) if a.aer is not None else {}
    out = {}
    for q in QUANTITIES:
        if q in given:
            out[q] = (given[q], None, "aero.axles" if a.axles is not None else "aero.aer")
        else:
            ref = getattr(a, q)
            out[q] = (_one(ref, q), ref, f"aero.{q}")
    return out


def _one(ref, quantity: str) -> MapData:
    if ref.columns is not None:
        frh, rrh, vals = read_run_list(ref.file, {"frh": ref.columns.frh, "rrh": ref.columns.rrh,
                                                  "value": ref.columns.value}, ref.ride_height_unit)
        return MapData(str(ref.file), frh, rrh, vals["value"], quantity=quantity)
    return read_map(ref.file, COLUMN[quantity])


def _axles(a) -> dict:
    ax = a.axles
    c = ax.columns
    frh, rrh, vals = read_run_list(ax.file, {"frh": c.frh, "rrh": c.rrh, "front": c.front, "rear": c.rear},
                                   ax.ride_height_unit)
    area = ax.reference_area_m2 if ax.values == "coefficient" else 1.0
    total = (vals["front"] + vals["rear"]) * area
    if (total <= 0).any():
        k = int((total <= 0).nonzero()[0][0])
        raise InputError(f"{ax.file}: run {k + 1}: front + rear downforce is not positive ({total[k]:g})")
    return {q: MapData(str(ax.file), frh, rrh, v, quantity=q)
            for q, v in (("czs", total), ("balance", vals["front"] * area / total))}


def _aer(a) -> dict:
    return dict(read_aer(a.aer.file).maps())


def floor(setup) -> tuple:
    """A quarter car's floor map: its ride heights [mm] and CzS [m^2], as read."""
    return read_floor_map(setup.aero.floor.file)
