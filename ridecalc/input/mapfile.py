"""Reading aero-map CSV files (grid or tidy) into plain arrays; no physics here.

Grid: the first row holds RRH values [mm], the first column FRH values [mm], the first cell is a
label, an empty cell is a missing value. Tidy: a header with ``frh_mm, rrh_mm`` and any of
``czs_m2, cds_m2, balance_front``, one row per point. Lines starting with ``#`` are comments.
A 1-D floor map (quarter car) has the columns ``rh_mm, czs_m2``.
"""

from __future__ import annotations

import contextlib
import csv
import itertools
import math
import operator
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ridecalc.errors import InputError
from ridecalc.input import safefile

TIDY_QUANTITIES = ("czs_m2", "cds_m2", "balance_front")
MAX_ABS_VALUE = 1e5  # no ride height [mm], coefficient [m^2], percentage or point count comes near it


@dataclass(frozen=True)
class MissingCell:
    file: str
    line: int
    column: int
    frh_mm: float
    rrh_mm: float

    def __str__(self) -> str:
        return (f"{self.file}:{self.line}: column {self.column}: missing value at "
                f"FRH {self.frh_mm:g} mm, RRH {self.rrh_mm:g} mm")


@dataclass(frozen=True)
class MapData:
    """Scattered points of one quantity; ``grid`` is set when they came from a full grid layout."""

    file: str
    frh_mm: np.ndarray
    rrh_mm: np.ndarray
    values: np.ndarray
    grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # frh axis, rrh axis, values (nan = missing)
    missing: list[MissingCell] = field(default_factory=list)
    quantity: str | None = None


MAX_CELLS = 2_000_000  # a 1 mm grid of 1,000 x 1,000 mm is half of it


def _text(path: Path, what: str) -> str:
    """A data file's text (UTF-8, a byte-order mark allowed), or an error naming it."""
    try:
        text = safefile.read_bytes(path, f"{what} file").decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{path}: {what} file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: the {what} file is a folder, expected a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot be read ({exc})") from None
    if "\0" in text:
        line = text[: text.index("\0")].count("\n") + 1
        raise InputError(f"{path}:{line}: the {what} file holds NUL bytes: not a text CSV")
    return text


def _csv(path: Path, text: str):
    """``csv.reader`` over the lines of ``text``, its errors (a field over 128 kB, a stray quote) as
    InputErrors naming the line."""
    reader = csv.reader(text.splitlines())
    try:
        yield from reader
    except csv.Error as exc:
        raise InputError(f"{path}:{reader.line_num + 1}: not a valid CSV row ({exc})") from None


def _rows(path: Path, what: str = "aero map", text: str | None = None) -> list[tuple[int, list[str]]]:
    """The data rows of a CSV (line number, stripped cells): blank and ``#`` comment rows skipped."""
    text = _text(path, what) if text is None else text
    out, cells = [], 0
    for n, row in enumerate(_csv(path, text), start=1):
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        cells += len(row)
        if cells > MAX_CELLS:
            raise InputError(f"{path}:{n}: the {what} file holds more than {MAX_CELLS:,} cells; ridecalc reads "
                             "maps, tracks and profiles of at most that size (resample it)")
        out.append((n, [c.strip() for c in row]))
    if not out:
        raise InputError(f"{path}: the file holds no data")
    return out


def _number(path: Path, line: int, col: int | None, text: str, what: str,
            limit: float | None = MAX_ABS_VALUE) -> float:
    """A cell as a finite number (within ``limit`` in magnitude), or an error naming its place."""
    at = f"{path}:{line}: " + (f"column {col}: " if col is not None else "")
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{at}expected a number for {what}, found {text!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{at}expected a finite number for {what}, found {text!r}")
    if limit is not None and abs(v) > limit:
        raise InputError(f"{at}{what} of {text} is beyond any plausible value (|value| <= {limit:g}): "
                         "check the units")
    return v


def _axis_check(path: Path, values: list[float], name: str, places: list[tuple[int, int]]) -> None:
    """A grid axis strictly increasing; ``places[i]`` is the (line, column) of ``values[i]``."""
    for i in range(1, len(values)):
        line, col = places[i]
        if values[i] == values[i - 1]:
            raise InputError(f"{path}:{line}: column {col}: {name} value {values[i]:g} is repeated")
        if values[i] < values[i - 1]:
            raise InputError(f"{path}:{line}: column {col}: {name} values must increase "
                             f"({values[i - 1]:g} then {values[i]:g})")


def tidy_columns(path: str | Path) -> list[str]:
    """The quantity columns of a tidy map file; empty for a grid file."""
    _, header = _rows(Path(path))[0]
    low = [h.lower() for h in header]
    if "frh_mm" in low and "rrh_mm" in low:
        return [q for q in TIDY_QUANTITIES if q in low]
    return []


def read_map(path: str | Path, quantity: str | None = None) -> MapData:
    """Read a grid or tidy map file. For a tidy file ``quantity`` picks the column."""
    path = Path(path)
    rows = _rows(path)
    header_line, header = rows[0]
    low = [h.lower() for h in header]
    if "frh_mm" in low and "rrh_mm" in low:
        return _read_tidy(path, rows, low, quantity)
    return _read_grid(path, rows)


def _read_grid(path: Path, rows) -> MapData:
    header_line, header = rows[0]
    if len(header) < 3:
        raise InputError(f"{path}:{header_line}: a grid map needs a label cell and at least two RRH values")
    rrh = [_number(path, header_line, c + 1, t, "RRH [mm]") for c, t in enumerate(header[1:], start=1)]
    _axis_check(path, rrh, "RRH", [(header_line, c) for c in range(2, len(header) + 1)])
    frh, vals, missing, frh_lines = [], [], [], []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise InputError(f"{path}:{line}: ragged row: {len(row)} cells, the header has {len(header)}")
        f = _number(path, line, 1, row[0], "FRH [mm]")
        frh.append(f)
        frh_lines.append(line)
        out = []
        for c, t in enumerate(row[1:], start=2):
            if t == "":
                missing.append(MissingCell(str(path), line, c, f, rrh[c - 2]))
                out.append(np.nan)
            else:
                out.append(_number(path, line, c, t, f"the value at FRH {f:g}, RRH {rrh[c - 2]:g}"))
        vals.append(out)
    if len(frh) < 2:
        raise InputError(f"{path}: a grid map needs at least two FRH rows")
    _axis_check(path, frh, "FRH", [(line, 1) for line in frh_lines])
    fa, ra, v = np.array(frh), np.array(rrh), np.array(vals)
    ff, rr = np.meshgrid(fa, ra, indexing="ij")
    ok = np.isfinite(v)
    return MapData(str(path), ff[ok], rr[ok], v[ok], grid=(fa, ra, v), missing=missing)


def _read_tidy(path: Path, rows, low: list[str], quantity: str | None) -> MapData:
    present = [q for q in TIDY_QUANTITIES if q in low]
    if quantity is None:
        if len(present) != 1:
            raise InputError(f"{path}: a tidy map with columns {present} needs the quantity to be named")
        quantity = present[0]
    if quantity not in low:
        raise InputError(f"{path}:{rows[0][0]}: expected a column '{quantity}' (found {', '.join(low)})")
    i_f, i_r, i_q = low.index("frh_mm"), low.index("rrh_mm"), low.index(quantity)
    f, r, v, missing = [], [], [], []
    first_line: dict[tuple[float, float], int] = {}
    for line, row in rows[1:]:
        if len(row) != len(low):
            raise InputError(f"{path}:{line}: ragged row: {len(row)} cells, the header has {len(low)}")
        fv = _number(path, line, i_f + 1, row[i_f], "frh_mm")
        rv = _number(path, line, i_r + 1, row[i_r], "rrh_mm")
        if (fv, rv) in first_line:
            raise InputError(f"{path}:{line}: the point FRH {fv:g}, RRH {rv:g} is given twice "
                             f"(first on line {first_line[(fv, rv)]})")
        first_line[(fv, rv)] = line
        if row[i_q] == "":
            missing.append(MissingCell(str(path), line, i_q + 1, fv, rv))
            continue
        f.append(fv)
        r.append(rv)
        v.append(_number(path, line, i_q + 1, row[i_q], quantity))
    return MapData(str(path), np.array(f), np.array(r), np.array(v), missing=missing, quantity=quantity)


def is_floor_map(path: str | Path) -> bool:
    """A quarter car's floor map: its header has ``rh_mm`` and ``czs_m2``."""
    _, header = _rows(Path(path))[0]
    low = [h.lower() for h in header]
    return "rh_mm" in low and "czs_m2" in low


def read_floor_map(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Quarter-car floor map: columns ``rh_mm, czs_m2``; rh strictly increasing, 4 points or more."""
    rh, cz = _two_columns(path, ("rh_mm", "czs_m2"), "floor map")
    if rh.size < 4:
        raise InputError(f"{path}: a floor map needs at least 4 points (found {rh.size})")
    return rh, cz


def _two_columns(path: str | Path, names: tuple[str, str], what: str) -> tuple[np.ndarray, np.ndarray]:
    path = Path(path)
    rows = _rows(path)
    line0, header = rows[0]
    low = [h.lower() for h in header]
    if any(n not in low for n in names):
        raise InputError(f"{path}:{line0}: a {what} needs the columns {', '.join(names)} (found {', '.join(header)})")
    i, j = low.index(names[0]), low.index(names[1])
    a, b = [], []
    for line, row in rows[1:]:
        if len(row) != len(low):
            raise InputError(f"{path}:{line}: ragged row: {len(row)} cells, the header has {len(low)}")
        x = _number(path, line, i + 1, row[i], names[0])
        if a and x <= a[-1]:
            raise InputError(f"{path}:{line}: column {i + 1}: {names[0]} must increase ({a[-1]:g} then {x:g})")
        a.append(x)
        b.append(_number(path, line, j + 1, row[j], names[1]))
    if len(a) < 2:
        raise InputError(f"{path}: a {what} needs at least two rows")
    return np.array(a), np.array(b)


def read_speed_trace(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Manoeuvre from a CSV with columns ``time_s, speed_kph``."""
    t, v = _two_columns(path, ("time_s", "speed_kph"), "speed trace")
    if (v < 0).any():
        raise InputError(f"{path}: speed_kph must not be negative")
    return t - t[0], v


def read_road_profile(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Road profile from a CSV with columns ``distance_m, height_mm``; returned in metres."""
    s, z = _two_columns(path, ("distance_m", "height_mm"), "road profile")
    return s, z * 1e-3


TRACK_MIN_POINTS = 10


def read_track(path: str | Path) -> tuple[str, np.ndarray, np.ndarray]:
    """A track CSV: a closed race line ``x_m, y_m`` (the TUM racetrack database's format: its
    header is a ``#`` comment line, and further columns such as track widths are ignored), or
    ``distance_m, curvature_1_per_m`` (curvature positive to the left). Returns the kind
    (``"xy"`` or ``"curvature"``) and the two columns."""
    path = Path(path)
    text = _text(path, "track")
    rows = _rows(path, "track", text)
    first = text.splitlines()[0].strip()
    if first.startswith("#"):  # the header is a comment; every row is data
        header, data = [h.strip().lower() for h in first.lstrip("#").split(",")], rows
    else:
        header, data = [h.lower() for h in rows[0][1]], rows[1:]
    for kind, names in (("xy", ("x_m", "y_m")), ("curvature", ("distance_m", "curvature_1_per_m"))):
        if all(n in header for n in names):
            break
    else:
        raise InputError(f"{path}:1: a track needs the columns x_m, y_m (a closed race line) or distance_m, "
                         f"curvature_1_per_m (found {', '.join(header)})")
    i, j = header.index(names[0]), header.index(names[1])
    a, b = [], []
    for line, row in data:
        if len(row) < len(header):
            raise InputError(f"{path}:{line}: ragged row: {len(row)} cells, the header has {len(header)}")
        a.append(_number(path, line, i + 1, row[i], names[0]))
        b.append(_number(path, line, j + 1, row[j], names[1]))
        if kind == "curvature" and len(a) > 1 and a[-1] <= a[-2]:
            raise InputError(f"{path}:{line}: column {i + 1}: distance_m must increase ({a[-2]:g} then {a[-1]:g})")
    if len(a) < TRACK_MIN_POINTS:
        raise InputError(f"{path}: a track needs at least {TRACK_MIN_POINTS} points (found {len(a)})")
    x, y = np.array(a), np.array(b)
    if kind == "xy":
        step = np.hypot(np.diff(x), np.diff(y))
        if (step <= 0).any():
            k = int(np.flatnonzero(step <= 0)[0])
            raise InputError(f"{path}: points {k + 1} and {k + 2} of the race line coincide")
    return kind, x, y


def read_run_list(path: str | Path, columns: dict[str, str], unit: str = "mm") -> tuple[np.ndarray, np.ndarray,
                                                                                        dict[str, np.ndarray]]:
    """A run list (CFD or rig export) in its own column names: ``columns`` maps ``frh``, ``rrh``
    and each wanted quantity to a column; other columns are ignored. Ride heights in ``unit``
    (mm or m) are returned in mm, negative ones kept (the data's domain is what it is)."""
    path = Path(path)
    rows = _rows(path)
    line0, header = rows[0]
    names = [h.strip() for h in header]
    idx = {}
    for key, col in columns.items():
        if col not in names:
            raise InputError(f"{path}:{line0}: no column {col!r} (for {key}); the columns are {', '.join(names)}")
        idx[key] = names.index(col)
    out = {key: [] for key in columns}
    for line, row in rows[1:]:
        if len(row) != len(names):
            raise InputError(f"{path}:{line}: ragged row: {len(row)} cells, the header has {len(names)}")
        for key, i in idx.items():
            out[key].append(_number(path, line, i + 1, row[i], f"{key} ({columns[key]})"))
    if len(out["frh"]) < 10:
        raise InputError(f"{path}: a run list needs at least 10 runs (found {len(out['frh'])})")
    scale = 1e3 if unit == "m" else 1.0
    frh, rrh = np.array(out.pop("frh")) * scale, np.array(out.pop("rrh")) * scale
    return frh, rrh, {k: np.array(v) for k, v in out.items()}


# --- VI-grade / Adams .aer (TeimOrbit) ---------------------------------------------------------
AER_LENGTH_MM = {"mm": 1.0, "millimeter": 1.0, "millimetre": 1.0, "cm": 10.0, "centimeter": 10.0, "m": 1e3,
                 "meter": 1e3, "metre": 1e3, "in": 25.4, "inch": 25.4}
AER_FORCE_N = {"n": 1.0, "newton": 1.0, "kn": 1e3, "kilonewton": 1e3, "kilo_newton": 1e3, "lbf": 4.448222,
               "pound_force": 4.448222}
AER_TIME_S = {"s": 1.0, "sec": 1.0, "second": 1.0, "ms": 1e-3, "millisecond": 1e-3}
AER_SPEED_MPS = {"kmh": 1 / 3.6, "kph": 1 / 3.6, "km/h": 1 / 3.6, "mph": 0.44704, "m/s": 1.0, "mps": 1.0}
AER_TABLES = {"front_n": "FRONT_DOWNFORCE", "rear_n": "REAR_DOWNFORCE", "drag_n": "DRAG"}


@dataclass(frozen=True)
class AerMaps:
    """What a .aer file holds: front and rear downforce and drag [N] on an FRH x RRH grid [mm], at
    its reference speed [m/s] and air density [kg/m^3]."""

    file: str
    frh_mm: np.ndarray
    rrh_mm: np.ndarray
    tables: dict            # front_n, rear_n, drag_n: (n_frh, n_rrh)
    speed_mps: float
    density_kg_m3: float

    def coefficient_m2(self, key: str) -> np.ndarray:
        """A table as force / dynamic pressure at the reference: CzS or CdS [m^2]."""
        return self.tables[key] / (0.5 * self.density_kg_m3 * self.speed_mps ** 2)

    def maps(self) -> dict:
        """CzS, CdS [m^2] and balance (front fraction) as grid maps."""
        front, total = self.coefficient_m2("front_n"), self.coefficient_m2("front_n") + self.coefficient_m2("rear_n")
        ff, rr = np.meshgrid(self.frh_mm, self.rrh_mm, indexing="ij")
        return {q: MapData(self.file, ff.ravel(), rr.ravel(), v.ravel(), grid=(self.frh_mm, self.rrh_mm, v), quantity=q)
                for q, v in (("czs", total), ("cds", self.coefficient_m2("drag_n")), ("balance", front / total))}


def _teim_blocks(path: Path) -> dict:
    """TeimOrbit text as {block: {"attrs": {name: (unit, text, line)}, "sub": {sub: [(header, rows)]}}}:
    ``[BLOCK]``, ``(SUBBLOCK)``, ``name <unit> = value``, ``{column <unit> ...}`` then rows of cells;
    ``$`` and ``!`` start comments."""
    text = _text(path, ".aer")
    blocks: dict = {}
    block = sub = None
    table = None
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line[0] in "$!":
            continue
        if line.startswith("["):
            block, sub, table = line.strip("[] ").upper(), None, None
            if block in blocks:
                raise InputError(f"{path}:{n}: a second [{block}] block (the first is on line {blocks[block]['line']}): "
                                 "which one is meant? keep one")
            blocks[block] = {"attrs": {}, "sub": {}, "line": n}
        elif block is None:
            raise InputError(f"{path}:{n}: expected a [BLOCK] before {line[:30]!r} (is this a TeimOrbit .aer file?)")
        elif line.startswith("("):
            sub, table = line.strip("() ").upper(), None
        elif line.startswith("{"):
            names = [w for w in line.strip("{} ").replace("\t", " ").split() if not w.startswith("<")]
            table = (names, [], n)
            blocks[block]["sub"].setdefault(sub or "", []).append(table)
        elif "=" in line and table is None:
            left, value = (s.strip() for s in line.split("=", 1))
            parts = left.split()
            unit = next((p.strip("<>") for p in parts[1:] if p.startswith("<")), None)
            blocks[block]["attrs"][parts[0].lower()] = (unit, value.strip("'\""), n)
        elif table is not None:
            table[1].append((n, [c.strip("'\"") for c in line.replace(",", " ").split()]))
        else:
            raise InputError(f"{path}:{n}: cannot read {line[:40]!r} in [{block}]")
    return blocks


def _aer_units(path: Path, blocks: dict) -> tuple[float, float, float, dict]:
    """Base length [mm per unit], force [N per unit], time [s per unit], and the user units'
    conversions to base units, from [UNITS] (attributes, or the (BASE) and (USER) tables)."""
    u = blocks.get("UNITS", {"attrs": {}, "sub": {}})
    base = {k: v[1].lower() for k, v in u["attrs"].items()}
    for names, rows, _ in u["sub"].get("BASE", []):
        if rows:
            base.update({k.lower(): c.lower() for k, c in zip(names, rows[0][1])})
    user = {}
    for names, rows, _ in u["sub"].get("USER", []):
        low = [x.lower() for x in names]
        if "conversion" in low:
            for line, cells in rows:
                if len(cells) == len(low):
                    user[cells[0].lower()] = _number(path, line, None, cells[low.index("conversion")],
                                                     "a conversion", None)
    length, force, time_ = base.get("length", "mm"), base.get("force", "newton"), base.get("time", "second")
    for name, value, table in (("length", length, AER_LENGTH_MM), ("force", force, AER_FORCE_N),
                               ("time", time_, AER_TIME_S)):
        if value not in table:
            raise InputError(f"{path}: [UNITS] {name} {value!r} is not one ridecalc knows "
                             f"(expected one of {', '.join(table)})")
    return AER_LENGTH_MM[length], AER_FORCE_N[force], AER_TIME_S[time_], user


def read_aer(path: str | Path) -> AerMaps:
    """A VI-grade/Adams ``.aer`` aero map: [TEST_CONDITIONS] reference_velocity and
    reference_density; [FRONT_DOWNFORCE], [REAR_DOWNFORCE] and [DRAG] each with a (Z_DATA) column of
    rear ride heights and an (XY_DATA) table of rows ``FRH, value at each RRH`` (forces)."""
    path = Path(path)
    blocks = _teim_blocks(path)
    mm, newton, second, user = _aer_units(path, blocks)
    tc = blocks.get("TEST_CONDITIONS")
    if tc is None:
        raise InputError(f"{path}: no [TEST_CONDITIONS] block (its reference_velocity and reference_density "
                         "turn the forces into coefficients)")
    for key in ("reference_velocity", "reference_density"):
        if key not in tc["attrs"]:
            raise InputError(f"{path}: [TEST_CONDITIONS] has no {key}")
    unit, text, line = tc["attrs"]["reference_velocity"]
    v = _number(path, line, None, text, "reference_velocity")
    if unit is not None and unit.lower() in user:  # to base length per base time
        speed = v * user[unit.lower()] * mm * 1e-3 / second
    elif unit is not None and unit.lower() in AER_SPEED_MPS:
        speed = v * AER_SPEED_MPS[unit.lower()]
    elif unit is None:
        speed = v * mm * 1e-3 / second
    else:
        raise InputError(f"{path}:{line}: reference_velocity unit <{unit}> is not defined in [UNITS] (USER) "
                         f"nor one ridecalc knows ({', '.join(AER_SPEED_MPS)})")
    if not 1.0 <= speed <= 200.0:
        raise InputError(f"{path}:{line}: reference_velocity is {speed:.4g} m/s: expected 1 to 200 m/s; check its unit")
    _, text, line = tc["attrs"]["reference_density"]
    rho = _number(path, line, None, text, "reference_density")
    if not 0.3 <= rho <= 3.0:  # kg/m^3; a density in base units (kg/mm^3) is converted
        rho_si = rho / (mm * 1e-3) ** 3
        if not 0.3 <= rho_si <= 3.0:
            raise InputError(f"{path}:{line}: reference_density {rho:g}: expected air in kg/m^3 (about 1.2)")
        rho = rho_si
    tables, axes = {}, None
    for key, name in AER_TABLES.items():
        if name not in blocks:
            raise InputError(f"{path}: no [{name}] block (found {', '.join(sorted(blocks))})")
        tables[key], ax = _aer_table(path, name, blocks[name], mm, user)
        if axes is None:
            axes = ax
        elif not (np.array_equal(axes[0], ax[0]) and np.array_equal(axes[1], ax[1])):
            raise InputError(f"{path}: [{name}] has other ride heights than [{AER_TABLES['front_n']}]")
        tables[key] = tables[key] * newton
    drag = tables.get("drag_n")
    if drag is not None and (drag < 0).any():
        i, j = np.argwhere(drag < 0)[0]
        raise InputError(f"{path}: [{AER_TABLES['drag_n']}] is negative at FRH {axes[0][i]:g} mm, RRH {axes[1][j]:g} mm "
                         f"({drag[i, j]:g} N): drag acts against the motion, ridecalc takes it positive")
    total = tables["front_n"] + tables["rear_n"]
    if (total <= 0).any():
        i, j = np.argwhere(total <= 0)[0]
        raise InputError(f"{path}: front + rear downforce is not positive at FRH {axes[0][i]:g} mm, RRH "
                         f"{axes[1][j]:g} mm ({total[i, j]:g} N): ridecalc takes downforce positive")
    return AerMaps(str(path), axes[0], axes[1], tables, speed, rho)


def _aer_table(path: Path, name: str, block: dict, mm: float, user: dict):
    z = block["sub"].get("Z_DATA")
    xy = block["sub"].get("XY_DATA")
    if not z or not xy:
        raise InputError(f"{path}: [{name}] needs a (Z_DATA) column of rear ride heights and an (XY_DATA) table")
    _, zrows, zline = z[0]
    rrh = [_number(path, ln, None, c[0], f"[{name}] (Z_DATA) rear ride height") for ln, c in zrows]
    frh, vals = [], []
    _, xyrows, xyline = xy[0]
    for ln, cells in xyrows:
        if len(cells) != len(rrh) + 1:
            raise InputError(f"{path}:{ln}: [{name}] (XY_DATA) row has {len(cells)} cells: expected the FRH and "
                             f"one value per rear ride height ({len(rrh)})")
        frh.append(_number(path, ln, None, cells[0], f"[{name}] front ride height"))
        vals.append([_number(path, ln, None, c, f"[{name}] value") for c in cells[1:]])
    if len(rrh) < 2 or len(frh) < 2:
        raise InputError(f"{path}:{xyline}: [{name}] needs at least two front and two rear ride heights")
    scale = user.get("ride_height", 1.0) * mm  # the ride-height user unit, to base length, to mm
    f, r = np.array(frh) * scale, np.array(rrh) * scale
    for axis, what, line in ((f, "front", xyline), (r, "rear", zline)):
        if (np.diff(axis) <= 0).any():
            raise InputError(f"{path}:{line}: [{name}] {what} ride heights must increase")
    return np.array(vals), (f, r)


# --- logger exports (MoTeC i2, AiM Race Studio, or a plain CSV with a units row) ----------------
LOG_FIRST_CHANNELS = ("time", "distance")
MAX_LOG_HEAD_ROWS = 10_000  # rows above the first sample (an export has a dozen of metadata)


@dataclass(frozen=True)
class LogFile:
    """A logger's CSV export: the metadata rows above the channels (``"Format","MoTeC CSV File"``,
    ``"Venue",...``), the channel names, their units and the samples of the channels read (nan
    where a cell is empty)."""

    file: str
    kind: str                 # "MoTeC", "AiM" or "CSV"
    channels: list[str]
    units: list[str]
    samples: dict[int, np.ndarray]  # column index -> its samples, for the channels read
    header_line: int

    def index(self, name: str, what: str) -> int:
        """A channel's column by its name (case and spaces as in the file, then case-insensitive)."""
        names = [c.strip() for c in self.channels]
        if name in names:
            return names.index(name)
        low = [c.lower() for c in names]
        if name.strip().lower() not in low:
            raise InputError(f"{self.file}:{self.header_line}: no channel {name!r} (for {what}); the channels "
                             f"are {', '.join(repr(c) for c in names)}")
        return low.index(name.strip().lower())

    def column(self, name: str, what: str) -> tuple[np.ndarray, str]:
        """A channel's samples and its unit (one the reader was asked for, see :func:`read_log`)."""
        k = self.index(name, what)
        if k not in self.samples:
            raise KeyError(f"{self.file}: channel {name!r} was not read (read_log(..., channels=[...]))")
        return self.samples[k], self.units[k]


def read_log(path: str | Path, channels: list[str | None] | None = None) -> LogFile:
    """A logger export: metadata rows, then a row of channel names starting with Time or Distance,
    a row of units, then the samples (blank rows anywhere are skipped).

    ``channels``: the names of the channels to read (None entries ignored; a name the file does not
    hold is left for :meth:`LogFile.column` to report); the first channel (time or distance) is
    always read. None reads every channel. The file is read as a stream and only those columns kept,
    as float64: memory is about their size, not the file's (a 190 MB log of 6.8 million samples took
    5 GB read whole)."""
    path = Path(path)
    with _open_log(path) as stream:
        reader = csv.reader(_text_lines(path, stream))
        try:
            return _read_log(path, enumerate(reader, start=1), channels)
        except csv.Error as exc:
            raise InputError(f"{path}:{reader.line_num + 1}: not a valid CSV row ({exc})") from None
        except UnicodeDecodeError as exc:
            raise InputError(f"{path}: cannot be read ({exc})") from None
        except OSError as exc:
            raise InputError(f"{path}: cannot be read ({exc.strerror or exc})") from None


@contextlib.contextmanager
def _open_log(path: Path):
    try:
        with safefile.open_text(path, "log file") as stream:
            yield stream
    except FileNotFoundError:
        raise InputError(f"{path}: log file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: the log file is a folder, expected a file") from None


def _text_lines(path: Path, stream):
    """The lines of a text stream; a NUL byte (a binary file) is an error naming its line."""
    for n, line in enumerate(stream, start=1):
        if "\0" in line:
            raise InputError(f"{path}:{n}: the log file holds NUL bytes: not a text CSV")
        yield line


def _read_log(path: Path, records, channels) -> LogFile:
    head: list[tuple[int, list[str]]] = []  # the rows above the first sample, stripped, blank ones skipped
    sample = None
    for n, row in records:
        r = [c.strip() for c in row]
        if not any(r):
            continue
        if _is_number(r[0]) and len(r) >= 2:
            sample = (n, row)
            break
        head.append((n, r))
        if len(head) > MAX_LOG_HEAD_ROWS:
            raise InputError(f"{path}: no sample in the first {MAX_LOG_HEAD_ROWS:,} rows: a logger export has its "
                             "channel names, a row of units and the samples at its top")
    kind = "CSV"
    if head and head[0][1][0].lower() == "format" and len(head[0][1]) > 1:
        kind = "MoTeC" if "motec" in head[0][1][1].lower() else "AiM" if "aim" in head[0][1][1].lower() else "CSV"
    # the channel row: the last row starting with Time or Distance before the first sample (an AiM
    # export's metadata has a "Time" row of its own, the session's clock)
    first = len(head)
    if first >= 1 and head[first - 1][1][0].lower() in LOG_FIRST_CHANNELS:
        raise InputError(f"{path}:{head[first - 1][0]}: the channel names are followed by the samples, with no row "
                         "of units between them: a MoTeC or AiM export has one (add it: s, km/h, mm, ...)")
    h = next((i for i in range(first - 2, -1, -1) if head[i][1][0].lower() in LOG_FIRST_CHANNELS
              and sum(bool(c) for c in head[i][1]) >= 2), None)
    if h is None:
        raise InputError(f"{path}: no row of channel names starting with Time or Distance followed by a row of "
                         "units, then the samples (a MoTeC i2 or AiM CSV export)")
    line, names = head[h]
    names = names[:max(i for i, c in enumerate(names) if c) + 1]
    seen: dict[str, int] = {}
    for i, c in enumerate(names):
        if c and c.lower() in seen:
            raise InputError(f"{path}:{line}: two channels are named {c!r} (columns {seen[c.lower()] + 1} and {i + 1}): "
                             "rename one in the export, ridecalc would not know which to read")
        seen[c.lower()] = i
    _, units = head[h + 1]
    units = (units + [""] * len(names))[:len(names)]
    log = LogFile(str(path), kind, names, units, {}, line)
    cols = list(range(len(names)))
    if channels is not None:
        cols = sorted({0} | {log.index(c, "") for c in channels if c is not None and _has(log, c)})
    rows = _Samples(path, names, cols)
    for n, r in head[h + 2:]:  # rows of text (skipped) or a short row between the units and the first sample
        rows.add_slow(n, r)
    if sample is not None:
        rows.add(itertools.chain([sample], records))
    if rows.count < 2:
        raise InputError(f"{path}: the log holds fewer than two samples")
    return LogFile(str(path), kind, names, units, rows.columns(), line)


def _has(log: LogFile, name: str) -> bool:
    try:
        log.index(name, "")
    except InputError:
        return False
    return True


class _Samples:
    """The samples of the chosen columns, row by row into one flat float64 buffer (8 bytes a value,
    not a Python float and a list slot each)."""

    def __init__(self, path: Path, names: list[str], cols: list[int]):
        self.path, self.names, self.cols, self.width = path, names, cols, len(names)
        self.flat = array("d")

    @property
    def count(self) -> int:
        return len(self.flat) // len(self.cols)

    def add(self, records) -> None:
        """CSV records (line, unstripped cells): the common row in one step (float() takes the
        spaces a strip would remove), any other by :meth:`add_slow`, which says what is wrong."""
        width, extend, slow, cols = self.width, self.flat.extend, self.add_slow, self.cols
        cells = operator.itemgetter(*cols) if len(cols) > 1 else (lambda row: (row[cols[0]],))
        for n, row in records:
            if len(row) >= width:
                try:
                    extend(tuple(map(float, cells(row))))
                    continue
                except ValueError:
                    pass  # a row of text, an empty cell or a bad one
            slow(n, [c.strip() for c in row])

    def add_slow(self, n: int, r: list[str]) -> None:
        """One stripped row: skipped unless its first cell is a number; then whole, or an error."""
        if not r or not _is_number(r[0]):
            return  # a blank row, or a row of text between the units and the samples
        if len(r) < self.width:
            raise InputError(f"{self.path}:{n}: ragged row: {len(r)} cells, the channel row has {self.width}")
        self.flat.extend([_log_cell(self.path, n, r[i], i, self.names) for i in self.cols])

    def columns(self) -> dict[int, np.ndarray]:
        data = np.frombuffer(self.flat, dtype=np.float64).reshape(self.count, len(self.cols))
        out = {}
        for j, i in enumerate(self.cols):
            x = data[:, j].copy()
            x[~np.isfinite(x)] = np.nan  # an infinite cell is a missing one, as _log_cell has it
            out[i] = x
        del data
        self.flat = array("d")
        return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _log_cell(path: Path, line: int, text: str, col: int, names: list[str]) -> float:
    if text == "":
        return np.nan
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{path}:{line}: column {col + 1} ({names[col]}): expected a number, found {text!r}") from None
    return v if math.isfinite(v) else np.nan
