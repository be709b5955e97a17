"""What `map` and `check` show: map domains, holes and fit quality; the resolved configuration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ridecalc.analysis import aeromaps
from ridecalc.errors import InputError
from ridecalc.input.config import Setup
from ridecalc.input import uncertainty
from ridecalc.input.mapfile import read_map
from ridecalc.physics import aero
from ridecalc.physics import car as carmod

MM = 1e-3


def _points(points, n: int, what: str) -> list[tuple]:
    """``--at`` values with ``n`` numbers each (2 for an aero map: FRH,RRH; 1 for a floor: RH)."""
    for p in points:
        if len(p) != n:
            example = "--at 10,30 (FRH,RRH in mm)" if n == 2 else "--at 12 (RH in mm)"
            raise InputError(f"--at {','.join(f'{v:g}' for v in p)}: {what} takes {example}")
    return list(points)


WORST_POINTS = 3


BALANCE = "front fraction"  # a balance map's own unit; shown in % (and %-points), as everywhere else


def _fit_rows(label: str, data, surf, points, unit: str, choice: aero.FitChoice) -> list[list]:
    x0, x1, y0, y1 = surf.domain
    res = data.values - surf(data.frh_mm, data.rrh_mm)
    pct = 100.0 if unit == BALANCE else 1.0   # balance values in % front, residuals in %-points
    diff_unit, value_unit = ("%-points", "% front") if unit == BALANCE else (unit, unit)
    rows = [[label, "points", data.values.size, ""], [label, "frh_min_mm", x0, ""], [label, "frh_max_mm", x1, ""],
            [label, "rrh_min_mm", y0, ""], [label, "rrh_max_mm", y1, ""], [label, "missing_cells", len(data.missing), ""],
            [label, "fit", surf.method, _fit_note(choice)],
            [label, "fit_rms_residual", pct * float(np.sqrt(np.mean(res ** 2))), diff_unit],
            [label, "fit_max_residual", pct * float(np.max(np.abs(res))), diff_unit]]
    if np.any(res != 0):
        for k in np.argsort(-np.abs(res))[:WORST_POINTS]:
            rows.append([label, f"worst at FRH {data.frh_mm[k]:.4g} RRH {data.rrh_mm[k]:.4g}", pct * float(res[k]),
                         f"data {pct * data.values[k]:.4g}, fit {pct * (data.values[k] - res[k]):.4g}"])
    rows += _held_out_rows(label, data, choice, unit, pct, diff_unit)
    for m in data.missing:
        rows.append([label, f"missing FRH {m.frh_mm:g} RRH {m.rrh_mm:g}", f"line {m.line}, column {m.column}",
                     f"fit gives {float(surf(m.frh_mm, m.rrh_mm)):.4g}"])
    if surf.eq2 is not None:
        for i, a in enumerate(surf.eq2, start=1):
            rows.append([label, f"eq2_a{i}", float(a), "per mm^k" + (" (of the front fraction)" if pct != 1 else "")])
    for f, r in points:
        inside = bool(surf.inside(f, r))
        rows.append([label, f"value at FRH {f:g} RRH {r:g}", pct * float(surf(f, r)),
                     value_unit + ("" if inside else " (outside the map: extrapolated)")])
    return rows


def _fit_note(choice: aero.FitChoice) -> str:
    return f"kernel {choice.kernel}, smoothing {choice.smoothing:g}" if choice.method == "rbf" else ""


def _held_out_rows(label: str, data, choice: aero.FitChoice, unit: str, pct: float = 1.0,
                   diff_unit: str | None = None) -> list[list]:
    """Each point predicted by the fit made without it, for the Eq. 2 polynomial and the rbf fit
    (the chosen one's kernel and smoothing, or the defaults), and which of the two does better."""
    rbf = choice if choice.method == "rbf" else aero.FitChoice("rbf")
    rms = {}
    rows = []
    for c in (aero.FitChoice("polynomial"), rbf):
        try:
            err, how = aero.held_out(data, c)
        except InputError:  # too few points for that fit: nothing to compare
            continue
        rms[c.method] = pct * float(np.sqrt(np.mean(err ** 2)))
        rows.append([label, f"held_out_rms_{c.method}", rms[c.method], f"{diff_unit or unit}, {how}" +
                     (f", {c.kernel} s={c.smoothing:g}" if c.method == "rbf" else "")])
    if len(rms) == 2:
        p, r = rms["polynomial"], rms["rbf"]
        best = "rbf" if r < p else "polynomial" if p < r else "neither"
        rows.append([label, "better_on_held_out_points", best, f"rms {r:.4g} (rbf) vs {p:.4g}"])
    return rows


@dataclass(frozen=True)
class Fitted:
    """One map quantity: its points (in the unit the fit is in) and its fit."""

    label: str
    unit: str
    data: object     # MapData
    surface: aero.Surface
    choice: aero.FitChoice


def fitted_file(path, choice: aero.FitChoice, columns: dict | None = None, unit: str = "mm") -> list[Fitted]:
    """The quantities of one map file (a grid, each quantity column of a tidy file, or with
    ``columns`` the named columns of a run list: ``frh``, ``rrh`` and one or more values), fitted."""
    from ridecalc.input.mapfile import MapData, read_aer, read_run_list, tidy_columns

    if columns is not None:
        frh, rrh, vals = read_run_list(path, columns, unit)
        if frh.size:
            carmod.check_span([("FRH", frh.min(), frh.max()), ("RRH", rrh.min(), rrh.max())], str(path),
                              "if its ride heights are in metres, say so: --ride-height-unit m")
        return [Fitted(name, f"as in column {col}", MapData(str(path), frh, rrh, vals[name], quantity=name),
                       aero.fit(MapData(str(path), frh, rrh, vals[name], quantity=name), choice), choice)
                for name, col in columns.items() if name not in ("frh", "rrh")]

    if str(path).lower().endswith(".aer"):
        units = {"czs": "m^2", "cds": "m^2", "balance": BALANCE}
        return [Fitted(q, units[q], d, aero.fit(d, choice), choice) for q, d in read_aer(path).maps().items()]
    out = []
    for q in tidy_columns(path) or [None]:
        data = read_map(path, q)
        out.append(Fitted(q or str(path), "as in the file", data, aero.fit(data, choice), choice))
    return out


def fitted_setup(setup) -> list[Fitted]:
    """A half car's CzS, CdS and balance: its points made absolute (reference, units, wing
    deltas) and the fitted surfaces the solver uses."""
    setup = carmod.require_half(setup, "map of a setup")
    maps = aeromaps.load(setup)
    out = []
    for q, unit in (("czs", "m^2"), ("cds", "m^2"), ("balance", BALANCE)):
        data = maps.sources[q]
        factor, offset = carmod.to_absolute(getattr(setup.aero, q), q, setup.aero.wings)
        absolute = type(data)(data.file, data.frh_mm, data.rrh_mm, data.values * factor + offset, data.grid,
                              data.missing)
        out.append(Fitted(q, unit, absolute, getattr(maps, q), carmod.fit_choice(setup.aero)))
    return out


EXPORT_STEP_MM = 1.0


def with_fit(setup, override: dict):
    """A half car with another map fit (``map --fit rbf --kernel ... --smoothing ...``); the keys
    not given stay the setup's own."""
    if not override or not isinstance(setup, carmod.HalfCarSetup):
        return setup
    a = setup.aero
    rbf = a.rbf.model_copy(update={k: override[k] for k in ("kernel", "smoothing") if k in override})
    return setup.model_copy(update={"aero": a.model_copy(update={"fit": override.get("fit", a.fit), "rbf": rbf})})


def file_fit(override: dict) -> aero.FitChoice:
    """The fit of a map file given on its own: the Eq. 2 polynomial unless told otherwise."""
    d = aero.FitChoice("rbf")
    return aero.FitChoice(override.get("fit", "polynomial"), override.get("kernel", d.kernel),
                          override.get("smoothing", d.smoothing))


def _flatten(d, prefix=""):
    """Each key of a setup's data by its dotted name; a list of mappings (the wings) by index, so
    that each row is one key the user can set (``aero.wings.0.angle_deg``)."""
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _flatten(v, key + ".")
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for i, x in enumerate(v):
                yield from _flatten(x, f"{key}.{i}.")
        else:
            yield key, v


MANOEUVRE_KEYS = {"ramp": ("from_kph", "to_kph", "duration_s"), "constant": ("speed_kph", "duration_s"),
                  "csv": ("file",), "log": ("file", "speed", "time", "distance", "frh", "rrh", "frh_offset_mm", "rrh_offset_mm")}


def applies(setup: Setup, key: str) -> bool:
    """Does the run use this key? Not the fields of another kind of manoeuvre (a car file's ramp
    under a setup's csv trace), a quarter car's sweep section, a tyre's Eq. 15 inputs when a
    vertical stiffness is given, or an empty description."""
    parts = key.split(".")
    if parts[0] == "manoeuvre" and len(parts) == 2 and parts[1] != "type":
        return parts[1] in MANOEUVRE_KEYS[setup.manoeuvre.type]
    if parts[0] == "sweep" and not isinstance(setup, carmod.HalfCarSetup):
        return False
    if parts[0] == "description":
        return bool(setup.description)
    tyre = None
    if parts[0] == "tyre" and len(parts) == 2:  # the quarter car's
        tyre = setup.tyre
    elif parts[0] == "tyres" and len(parts) == 3:
        tyre = getattr(setup.tyres, parts[1])
    if tyre is not None and tyre.vertical_stiffness_n_per_mm is not None:
        return parts[-1] not in ("pressure_bar", "camber_deg")
    return True


def _device_rows(b) -> list[list]:
    """What the devices come to on the car at rest: each axle's inertance at the wheel travel, a
    mass damper's own spring and damper and the body that moves on its own."""
    rows = []
    labels = ("front", "rear") if b.model.half else ("",)
    for axle, label in enumerate(labels):
        inert = b.col("inerter_wheel", axle)[0] * (1.0 if b.model.half else 0.5)
        if inert > 0:
            name = f"derived.{label}.axle_inertance_at_wheel_kg" if label else "derived.inertance_at_wheel_kg"
            rows.append([name, inert])
    if b.col("md_mass")[0] > 0:
        body, own = carmod.body_alone(b.col("m_sprung")[0], b.col("i_pitch")[0], b.col("md_mass")[0],
                                      b.col("md_x")[0])
        rows += [["derived.mass_damper.spring_n_per_mm", b.col("md_k")[0] * MM],
                 ["derived.mass_damper.damping_n_s_per_mm", b.col("md_c")[0] * MM],
                 ["derived.mass_damper.body_alone_kg", body]]
        if b.model.half:
            rows.append(["derived.mass_damper.body_alone_pitch_inertia_own_cg_kg_m2", own])
    return rows


def floor_rows(path, points) -> list[list]:
    """A quarter car's floor map (``rh_mm, czs_m2``): its range, peak, the slopes either side of
    it (the stall side's is what feeds porpoising) and values at the ride heights of ``points``."""
    from ridecalc.input.mapfile import read_floor_map

    points = _points(points, 1, "a floor map")
    rh, cz = read_floor_map(path)
    curve = aero.FloorCurve.from_points(rh, cz)
    fine = np.linspace(rh[0], rh[-1], 2001)
    slope = np.gradient(curve(fine), fine)
    below, above = fine < curve.peak_rh_mm, fine > curve.peak_rh_mm
    label = "floor"
    rows = [[label, "points", rh.size, ""], [label, "rh_min_mm", float(rh[0]), ""],
            [label, "rh_max_mm", float(rh[-1]), ""], [label, "fit", "cubic spline", "natural ends"],
            [label, "peak_rh_mm", curve.peak_rh_mm, ""], [label, "peak_czs_m2", curve.peak_czs_m2, "m^2"],
            [label, "stall_side_max_slope_m2_per_mm", float(slope[below].max()) if below.any() else np.nan,
             "below the peak: less downforce as the car drops"],
            [label, "attached_side_min_slope_m2_per_mm", float(slope[above].min()) if above.any() else np.nan,
             "above the peak"]]
    for (r,) in points:
        note = "m^2" + ("" if rh[0] <= r <= rh[-1] else " (outside the map: held at the end value)")
        rows.append([label, f"value at RH {r:g}", float(curve(r)), note])
    return rows


def map_rows(fits: list[Fitted], points) -> tuple[list[list], list[str], int]:
    """Each fitted map's rows (domain, fit, residuals, held-out errors, values at ``points``), the
    notes on missing cells, and how many cells are missing."""
    rows, notes = [], []
    for f in fits:
        rows += _fit_rows(f.label, f.data, f.surface, points, f.unit, f.choice)
        notes += [str(m) for m in f.data.missing]
    return rows, notes, sum(len(f.data.missing) for f in fits)


def aero_points(points) -> list[tuple]:
    return _points(points, 2, "an aero map")


def grid(setup: Setup) -> dict:
    """A half car's three fitted maps, absolute and with its wing deltas, on a 1 mm grid over the
    CzS map's domain (``frh_mm, rrh_mm, czs_m2, cds_m2, balance_front``): what a run list or a
    coarse grid becomes after the fit."""
    s = carmod.require_half(setup, "map --export")
    maps = aeromaps.load(s)
    x0, x1, y0, y1 = maps.czs.domain
    fx = np.arange(np.ceil(x0), np.floor(x1) + 1e-9, EXPORT_STEP_MM)
    fy = np.arange(np.ceil(y0), np.floor(y1) + 1e-9, EXPORT_STEP_MM)
    gx, gy = (a.ravel() for a in np.meshgrid(fx, fy, indexing="ij"))
    return {"frh_mm": gx, "rrh_mm": gy, "czs_m2": maps.czs(gx, gy), "cds_m2": maps.cds(gx, gy),
            "balance_front": maps.balance(gx, gy)}


def _uncertainty_rows(setup: Setup) -> list[list]:
    """One row per uncertain key: its distribution about the setup's value, in the key's unit
    (``uniform 14 +- 0.5``, ``normal 700, sd 21 (3 %)``); a correlated group's keys say so."""
    if setup.uncertainty is None:
        return []
    found, _ = uncertainty.inputs(setup)
    spreads = setup.uncertainty.spreads
    rows = []
    for u in found:
        text = u.describe()
        if u.group is not None:
            text += f" (correlated: uncertainty.groups.{u.group})"
        elif spreads[u.key].sd_pct is not None:
            text += f" ({spreads[u.key].sd_pct:g} %)"
        rows.append([f"uncertainty.{u.key}", text])
    for g, group in enumerate(setup.uncertainty.groups):
        rows.append([f"uncertainty.groups.{g}.covariance", str(group.covariance)])
    return rows


def _listed(values: list) -> str:
    """A list as the YAML would write it, numbers short (``[0, 0.0125, 0, 320]``)."""
    return "[" + ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values) + "]"


def resolved(setup: Setup) -> tuple[list[list], list[str]]:
    """The resolved configuration the run will use, key by key, plus what follows from it at rest
    (``derived.*``), and the maps' warnings (missing cells)."""
    rows = [[k, v if not isinstance(v, list) else _listed(v)] for k, v in _flatten(setup.model_dump(exclude_none=True))
            if applies(setup, k) and not k.startswith("uncertainty.")]
    rows += _uncertainty_rows(setup)
    warnings: list[str] = []
    if isinstance(setup, carmod.HalfCarSetup):
        b = aeromaps.batch([setup])
        maps = b.maps
        for q in ("czs", "cds", "balance"):
            warnings += [str(m) for m in maps.sources[q].missing]
        for axle, label in ((0, "front"), (1, "rear")):
            rows += [[f"derived.{label}.static_tyre_load_n", b.col("f_tyre_static", axle)[0]],
                     [f"derived.{label}.static_suspension_load_n", b.col("f_static", axle)[0]],
                     [f"derived.{label}.static_wheel_travel_mm", b.col("w_static", axle)[0] / MM],
                     [f"derived.{label}.static_tyre_deflection_mm", b.col("dr_static", axle)[0] / MM],
                     [f"derived.{label}.bump_stop_contact_spring_mm", b.col("spring.d_bump", axle)[0] / MM]]
        rows += [["derived.sprung_mass_kg", b.col("m_sprung")[0]], ["derived.cg_to_front_axle_m", b.col("a")[0]]]
    else:
        b = aeromaps.batch([setup])
        rows += [["derived.floor_peak_rh_mm", b.floor.peak_rh_mm], ["derived.floor_peak_czs_m2", b.floor.peak_czs_m2],
                 ["derived.static_wheel_travel_mm", b.col("w_static", 0)[0] / MM]]
    rows += _device_rows(b)
    if isinstance(setup, carmod.HalfCarSetup):
        old = [i for i, w in enumerate(setup.aero.wings) if hasattr(w, "quantity")]
        if old:
            warnings.append(f"aero.wings {', '.join(map(str, old))}: one-quantity entries (the form of 0.9), read "
                            "as before; one wing is one entry with one angle: {name: rear_flap, angle_deg: A, "
                            "reference_angle_deg: A0, czs: {b: [b1, b2, b3], c}, cds: {...}, balance: {...}}")
    return rows, warnings
