"""From a validated setup to model objects and the named parameter records the solvers read.

Coordinate system (owned here, used by every model): heights and heave positive up; wheel travel
``W`` and spring deflection positive in compression from full extension; pitch positive nose up;
FRH and RRH are the floor's heights above the road at the front and rear axle lines, positive
up. ``a`` and ``b`` are the distances from the sprung mass's centre of gravity to the front and
rear axle. Loads are per wheel unless a name says ``axle``.

A batch of B setups of one model is a ``CarBatch``: per setup a ``CORNER`` record per axle and a
``BODY`` record (the dtypes below), the motion-ratio tables, and the model's aero (a half car's
three fitted surfaces, a quarter car's floor curve); ``CarBatch.arrays`` is what kernels take.
"""

from __future__ import annotations

import functools

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from ridecalc.physics import aero
from ridecalc.physics.models import HALF, QUARTER, Layout
from ridecalc.input.config import HalfCarSetup, QuarterCarSetup, TyreCfg, UnitCfg
from ridecalc.physics.elements import (
    MM,
    NEVER,
    W_GRID_N,
    BumpStop,
    Damper,
    G,
    MotionRatio,
    SpringUnit,
    ThirdElement,
    Tyre,
    bump_force,
    motion_ratio_map,
    stop_si,
    third_element_force,
    tyre_rate,
)
from ridecalc.errors import InputError

# --- parameter records ------------------------------------------------------------------------
# Every compiled kernel reads a setup's parameters from named records (numpy structured dtypes,
# SI): one CORNER record per axle (the quarter car has one corner), holding one record per
# element, and one BODY record. A field is named after the element law's argument it feeds.


def _record(*fields) -> np.dtype:
    return np.dtype([(f, np.float64) if isinstance(f, str) else f for f in fields], align=True)


# spring/gas unit at the spring (Eqs. 10-11): preload [N], rate [N/m], deflection where the bump
# stop touches [m] (NEVER: no bump stop), the bump stop's law coefficients, droop-stop rate [N/m]
SPRING = _record("preload", "k", "d_bump", "e1", "e2", "e3", "e4", "k_stop")
# third (heave) element of the axle: motion ratio (0: there is none), preload [N], rate [N/m],
# travel at which it engages [m], its own bump stop (contact [m] and law); droop rate: the spring's
DAMPER_FIELDS = ("c_bump", "c_rebound", "knee", "c_bump_high", "c_rebound_high", "mult")
# the third element: its spring and bump stop, and its heave damper (mult 0: none)
# and its heave inerter [kg at the element]
THIRD = _record("mr", "preload", "k", "d_engage", "d_bump", "e1", "e2", "e3", "e4",
                *(f"damper_{n}" for n in DAMPER_FIELDS), "inerter")
# damper at the spring: bump and rebound slopes [N s/m], knee [m/s], slopes past the knee, multiplier
DAMPER = _record("c_bump", "c_rebound", "knee", "c_bump_high", "c_rebound_high", "mult")
# tyre (Eqs. 15-16): stiffness terms k0 [N/m], t2, t3; growth terms t7, t8; damping c [N s/m]
TYRE = _record("k0", "t2", "t3", "t7", "t8", "c")
# one axle's corner (per wheel unless named): the elements; unsprung mass [kg]; static ride height,
# wheel travel and tyre deflection [m]; static suspension and tyre loads [N]; decay reference [m];
# the inerter beside the spring: inertance [kg] and parasitic damping [N s/m], both at the spring;
# the axle's inertance at the wheel travel (both wheels, the heave inerter's too) [kg], and 1 where
# that changes with travel (a tabled motion ratio: the kernel reads the ratio at each step), else 0
CORNER = _record(("spring", SPRING), ("third", THIRD), ("damper", DAMPER), ("tyre", TYRE),
                 "m_unsprung", "rh_static", "w_static", "dr_static", "f_static", "f_tyre_static", "rh_ref",
                 "inerter", "inerter_c", "inerter_wheel", "inerter_tabled")
# the whole car: sprung mass [kg], CG to front and rear axle and wheelbase [m], pitch inertia
# [kg m^2], CG height [m], total mass [kg], driver's seat ahead of the CG [m]; air density [kg/m^3],
# drag height [m], 1/decay exponent (0: no decay), aero lag as a time constant [s] or a length
# [m] (tau = length / V; both 0: no lag), the quarter car's upper-body CzS [m^2]; plank contact
# stiffness [N/m] and damping [N s/m]; the maps' correlation: CzS and CdS factors, balance shift
# (a fraction, added); a tuned mass damper: its mass [kg] (0: none; within m_sprung and i_pitch),
# spring [N/m] and damping [N s/m], its place ahead of the CG [m]; the wings' Eq. 3 deltas beyond
# what the batch's maps carry (CzS, CdS [m^2], balance [fraction]: 0 where the setup's wings are
# the maps' own), so that a wing's angle can differ from setup to setup in one batch
BODY = _record("m_sprung", "a", "b", "wheelbase", "i_pitch", "h_cg", "m_total", "seat",
               "rho", "h_drag", "inv_decay", "lag_time", "lag_length", "upper_czs", "k_plank", "c_plank",
               "czs_scale", "cds_scale", "bal_shift", "md_mass", "md_k", "md_c", "md_x",
               "czs_wing", "cds_wing", "bal_wing")
AXLES = ("front", "rear")
# Axle indices for the compiled kernels, typed int64: a literal 0 or 1 at a call site would make
# numba compile a separate copy of every corner function for each axle.
FRONT = np.int64(0)
REAR = np.int64(1)
_EMPTY = np.zeros(0)
_EMPTY_COEFFS = np.zeros((0, 0, 4, 4))
_EMPTY_FLOOR = np.zeros((4, 0))


class CarArrays(NamedTuple):
    """What the compiled kernels get of a batch: the model's code (``models.Layout.code``), the
    parameter records, the motion-ratio tables and the model's aero (the half car's three fitted
    surfaces as edges and bicubic coefficients, the quarter car's floor curve; the other model's
    arrays are empty)."""

    model: int
    corner: np.ndarray    # (B, axles) CORNER
    body: np.ndarray      # (B,) BODY
    dtab: np.ndarray      # (B, axles, 2 W_GRID_N) spring deflection and its slope vs wheel travel
    czs_x: np.ndarray
    czs_y: np.ndarray
    czs_c: np.ndarray
    cds_x: np.ndarray
    cds_y: np.ndarray
    cds_c: np.ndarray
    bal_x: np.ndarray
    bal_y: np.ndarray
    bal_c: np.ndarray
    floor_rh: np.ndarray  # [mm]
    floor_c: np.ndarray


@dataclass(frozen=True)
class Corner:
    """Everything of one axle's corner: the elements and the per-wheel unsprung mass."""

    unit: SpringUnit
    damper: Damper
    tyre: Tyre
    third: ThirdElement | None
    unsprung_kg: float
    inerter_kg: float = 0.0                  # beside the spring, at the spring
    inerter_damping_n_s_per_mm: float = 0.0


def _corner(u: UnitCfg, t: TyreCfg, unsprung_kg: float) -> Corner:
    mr = (MotionRatio.constant(u.motion_ratio) if not isinstance(u.motion_ratio, list)
          else MotionRatio(tuple((float(a), float(b)) for a, b in u.motion_ratio)))
    bs = None if u.bump_stop is None else BumpStop(u.bump_stop.gap_mm, tuple(u.bump_stop.coefficients))
    unit = SpringUnit(u.spring_n_per_mm, mr, u.spring_preload_n, u.gas_preload_n, bs, u.droop_stop_n_per_mm)
    d = u.damper
    damper = Damper(d.bump_n_s_per_mm, d.rebound_n_s_per_mm, d.knee_mm_per_s, d.bump_high_n_s_per_mm,
                    d.rebound_high_n_s_per_mm, d.multiplier)
    tt = tuple(t.t) if t.t is not None else (0, 0, 0, t.vertical_stiffness_n_per_mm, 0, 0, 0, 0)
    tyre = Tyre(tuple(float(x) for x in tt), t.pressure_bar, t.camber_deg, t.radius_m, t.damping_n_s_per_mm)
    third = None
    if u.third_element is not None:
        te = u.third_element
        tbs = None if te.bump_stop is None else BumpStop(te.bump_stop.gap_mm, tuple(te.bump_stop.coefficients))
        td = te.damper
        tdamp = None if td is None else Damper(td.bump_n_s_per_mm, td.rebound_n_s_per_mm, td.knee_mm_per_s,
                                               td.bump_high_n_s_per_mm, td.rebound_high_n_s_per_mm, td.multiplier)
        third = ThirdElement(te.spring_n_per_mm, te.motion_ratio, te.preload_n, te.gap_mm, tbs, tdamp, te.inerter_kg)
    return Corner(unit, damper, tyre, third, unsprung_kg, u.inerter_kg, u.inerter_damping_n_s_per_mm)


def _static_wheel_travel(corner: Corner, load_n: float, dtab: np.ndarray) -> tuple[float, float]:
    """Static wheel travel and spring deflection under the static suspension load (per wheel).

    Newton on W with the exact slope of force x (1/MR) (a tabled ratio's own change included),
    kept inside a bracket that bisection narrows whenever a step would leave it.
    """
    from ridecalc.physics.elements import W_GRID_N, W_GRID_START_M, W_GRID_STEP_M, motion_ratio_map, spring_unit_force

    u = corner.unit
    pre = u.preload_n
    if u.bump_stop is not None and u.bump_stop.gap_mm < 0:
        pre += bump_force(-u.bump_stop.gap_mm * MM, *u.bump_stop.si())[0]
    k_spring, k_stop = u.spring_n_per_mm * 1e3, u.droop_stop_n_per_mm * 1e3

    def residual(w):
        d, s, ds = motion_ratio_map(w, dtab)
        f, k = spring_unit_force(d, pre, k_spring, NEVER, 0.0, 0.0, 0.0, 0.0, k_stop)
        return f * s - load_n, k * s * s + f * ds

    lo, hi = W_GRID_START_M, W_GRID_START_M + (W_GRID_N - 1) * W_GRID_STEP_M
    if residual(lo)[0] > 0 or residual(hi)[0] < 0:
        raise InputError(f"no static position carries the static load of {load_n:.0f} N per wheel within "
                         f"{lo / MM:g} to {hi / MM:g} mm of wheel travel: check the spring, preload and motion ratio")
    w = 0.0
    for _ in range(200):
        r, slope = residual(w)
        if r > 0:
            hi = min(hi, w)
        else:
            lo = max(lo, w)
        nxt = w - r / slope if slope > 0 else 0.5 * (lo + hi)
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi)
        if abs(nxt - w) < 1e-13:
            w = nxt
            break
        w = nxt
    return w, motion_ratio_map(w, dtab)[0]


@dataclass(frozen=True)
class Maps:
    czs: aero.Surface
    cds: aero.Surface
    balance: aero.Surface
    sources: dict = field(default_factory=dict)  # quantity -> MapData
    wings: dict = field(default_factory=dict)    # quantity -> the wings' Eq. 3 delta the surfaces carry (absolute)


def wing_offset(wings: list, quantity: str) -> float:
    """The Eq. 3 deltas of the wings on one map quantity (m^2, or points of balance): a wing's term
    for the quantity at its angle change, or a one-quantity entry's at its angle."""
    total = 0.0
    for w in wings:
        if hasattr(w, "quantity"):
            if w.quantity == quantity:
                total += aero.wing_delta(w.b, w.c, w.angle_deg)
        elif w.term(quantity) is not None:
            t = w.term(quantity)
            total += aero.wing_delta(t.b, t.c, w.alpha_deg)
    return total


def to_absolute(ref, quantity: str, deltas: list) -> tuple[float, float]:
    """Factor and offset that turn a map's values as given into the absolute ones the solver uses
    (m^2, or front fraction), the wings' Eq. 3 deltas included; ``ref`` None: already absolute."""
    offset = wing_offset(deltas, quantity)
    values = "absolute" if ref is None else ref.values
    if values == "coefficient":  # CzS or CdS = coefficient x reference area
        return ref.reference_area_m2, offset
    if quantity == "balance":
        if values == "delta_points":
            return 0.01, ref.reference_front_pct / 100.0 + offset / 100.0
        if values == "absolute":
            return 1.0, offset / 100.0
    else:
        if values == "percent_of_reference":
            return ref.reference_m2 / 100.0, offset
        if values == "absolute":
            return 1.0, offset
    raise AssertionError(values)  # validated with the config


def fit_choice(a) -> aero.FitChoice:
    """The map fit of a half car's aero section."""
    return aero.FitChoice(a.fit, a.rbf.kernel, float(a.rbf.smoothing))


def fit_maps(setup: HalfCarSetup, data: dict) -> Maps:
    """The setup's three maps fitted (its ``aero.fit``) and in absolute units with its wings' Eq. 3
    deltas, from their data (``ridecalc.input.aerodata.half_car``: quantity -> (MapData, its map
    reference or None when absolute, the key that named it)); a map that cannot be the car's (a
    unit slip) is refused naming its file and key."""
    a = setup.aero
    out, src = {}, {}
    choice = fit_choice(a)
    for q in ("czs", "cds", "balance"):
        d, ref, where = data[q]
        factor, offset = to_absolute(ref, q, a.wings)
        out[q], src[q] = aero.scaled(aero.fit(d, choice), factor, offset), d
        check_domain(setup, out[q].domain, f"{d.file}: {where}")
    return Maps(out["czs"], out["cds"], out["balance"], src, wings_absolute(a.wings))


def wings_absolute(wings: list) -> dict:
    """The wings' Eq. 3 deltas in the solver's units: CzS, CdS [m^2], the balance a fraction."""
    return {q: wing_offset(wings, q) * (0.01 if q == "balance" else 1.0) for q in ("czs", "cds", "balance")}


MIN_MAP_SPAN_MM = 1.0  # a map whose ride heights span less is in the wrong unit


UNIT_HINT = "if its ride heights are in metres, say so (ride_height_unit: m on a run list), or convert the file to mm"


def check_span(axes, where: str, hint: str = UNIT_HINT) -> None:
    """Refuse a map whose ride heights span under a millimetre on an axis ((name, lo, hi), mm): no
    car's map does; metres read as millimetres do."""
    for name, lo, hi in axes:
        span = hi - lo
        if span < MIN_MAP_SPAN_MM:
            raise InputError(f"{where}: the map's {name} spans only {lo:.4g}-{hi:.4g} mm ({span:.3g} mm): {hint}")


def check_domain(setup, domain: tuple, where: str) -> None:
    """Refuse a map whose ride heights cannot be the car's: spanning under a millimetre, or with the
    static heights further outside it than its own size (a unit slip: metres read as millimetres)."""
    x0, x1, y0, y1 = domain
    sr = setup.static_ride_height_mm
    axes = [("FRH", x0, x1, sr.front), ("RRH", y0, y1, sr.rear)] if hasattr(sr, "front") else [("RH", x0, x1, sr)]
    check_span([(name, lo, hi) for name, lo, hi, _ in axes], where)
    for name, lo, hi, static in axes:
        span = hi - lo
        off = max(lo - static, static - hi, 0.0)
        if off > span:
            raise InputError(f"{where}: the static {name} {static:g} mm lies {off:.4g} mm outside the map's "
                             f"{lo:.4g}-{hi:.4g} mm, more than the map's own size: {UNIT_HINT}; or check "
                             "static_ride_height_mm")


@dataclass(frozen=True)
class HalfCar:
    """The pitch-plane car of one setup: geometry, masses, corners, aero options."""

    setup: HalfCarSetup
    front: Corner
    rear: Corner


def half_car(setup: HalfCarSetup) -> HalfCar:
    m = setup.mass
    return HalfCar(setup, _corner(setup.suspension.front, setup.tyres.front, m.unsprung_front_kg),
                   _corner(setup.suspension.rear, setup.tyres.rear, m.unsprung_rear_kg))


@dataclass
class CarBatch:
    """B setups of one model (half car: sharing the first one's aero maps; quarter car: its floor
    map) as named records; ``arrays`` is what the compiled kernels take."""

    model: Layout
    corner: np.ndarray       # (B, axles) CORNER records
    body: np.ndarray         # (B,) BODY records
    dtab: np.ndarray         # (B, axles, 2 W_GRID_N) spring deflection and its slope on the wheel-travel grid
    setups: list
    maps: Maps | None = None
    floor: aero.FloorCurve | None = None

    @property
    def size(self) -> int:
        return self.body.shape[0]

    def col(self, name: str, axle: int | None = None) -> np.ndarray:
        """One parameter of every setup: a BODY field, or with ``axle`` a CORNER field (a dotted
        name reaches into an element: ``"spring.d_bump"``)."""
        rec = self.body if axle is None else self.corner[:, axle]
        for part in name.split("."):
            rec = rec[part]
        return rec

    @cached_property
    def arrays(self) -> CarArrays:
        if self.maps is not None:
            surf = [a for m in (self.maps.czs, self.maps.cds, self.maps.balance)
                    for a in (m.x_edges, m.y_edges, np.ascontiguousarray(m.coeffs))]
        else:
            surf = [_EMPTY, _EMPTY, _EMPTY_COEFFS] * 3
        fl = (self.floor.rh_mm, self.floor.coeffs) if self.floor is not None else (_EMPTY, _EMPTY_FLOOR)
        return CarArrays(self.model.code, self.corner, self.body, self.dtab, *surf, *fl)


@functools.lru_cache(maxsize=None)
def _offsets(dtype: np.dtype) -> dict[str, int]:
    """Each leaf field of a record type (dotted name) -> its index in the record seen as float64s."""
    out: dict[str, int] = {}

    def walk(dt, prefix: str, base: int) -> None:
        for name in dt.names:
            sub, off = dt.fields[name][:2]
            if sub.names:
                walk(sub, f"{prefix}{name}.", base + off)
            else:
                assert sub == np.float64, (name, sub)
                out[prefix + name] = (base + off) // 8

    walk(dtype, "", 0)
    return out


def _put(records: np.ndarray, index, values: dict) -> None:
    """Write ``values`` (dotted field names) into ``records[index]`` (its fields all float64), in one
    assignment."""
    where = _offsets(records.dtype)
    flat = records.view(np.float64).reshape(records.shape + (-1,))[index]
    flat[[where[n] for n in values]] = list(values.values())


def _static_corner(c: Corner, static_tyre_n: float, key: tuple) -> tuple[float, float, float]:
    """Static suspension load per wheel, wheel travel and spring deflection of one corner; kept for
    the next batch with the same corner and load (a sweep's, a study's or an optimiser's setups
    share most corners).

    ``key`` is where the corner sits in the setup file, so that an impossible corner names its key.
    """
    return _static_corner_kept(c, float(static_tyre_n), key)


@functools.lru_cache(maxsize=4096)
def _static_corner_kept(c: Corner, static_tyre_n: float, key: tuple) -> tuple[float, float, float]:
    dtab = c.unit.motion_ratio.deflection_table()
    fs = static_tyre_n - c.unsprung_kg * G
    if fs <= 0:
        raise InputError(f"the unsprung weight ({c.unsprung_kg * G:.0f} N per wheel) outweighs the static "
                         f"tyre load ({static_tyre_n:.0f} N per wheel): check the mass and its axle share",
                         key=("mass", "front_axle_share") if len(key) > 1 else ("mass", "unsprung_kg"))
    corner_load = fs
    if c.third is not None and c.third.gap_mm < 0:
        # engaged at static, squeezed by |gap|: its share of the static load follows from its own law
        t = c.third
        tbs, te = stop_si(t.bump_stop)
        f3, _ = third_element_force(0.0, t.motion_ratio, t.preload_n, t.spring_n_per_mm * 1e3, t.gap_mm * MM,
                                    tbs, *te, c.unit.droop_stop_n_per_mm * 1e3)
        corner_load = fs - 0.5 * f3
        if corner_load <= 0:
            raise InputError(f"the third element engaged at static would carry {0.5 * f3:.0f} N per wheel, more "
                             f"than the static suspension load ({fs:.0f} N per wheel)",
                             key=key + ("third_element", "gap_mm"))
    try:
        ws, ds = _static_wheel_travel(c, corner_load, dtab)
    except InputError as exc:
        raise InputError(str(exc), key=key + ("spring_n_per_mm",)) from None
    return fs, ws, ds


def _corner_values(c: Corner, static_tyre_n: float, rhs_m: float, rhref_m: float, key: tuple) -> dict:
    """One corner's CORNER record (dotted names) at its static load."""
    u = c.unit
    fs, ws, ds = _static_corner(c, static_tyre_n, key)
    gap, e = stop_si(u.bump_stop)
    vals = {"spring.preload": u.preload_n, "spring.k": u.spring_n_per_mm * 1e3, "spring.d_bump": ds + gap,
            "spring.e1": e[0], "spring.e2": e[1], "spring.e3": e[2], "spring.e4": e[3],
            "spring.k_stop": u.droop_stop_n_per_mm * 1e3}
    if c.third is not None:
        t = c.third
        tbs, te = stop_si(t.bump_stop)
        # a third element is there when it has a motion ratio (validated >= 0.1; absent: 0)
        vals.update({"third.mr": t.motion_ratio, "third.preload": t.preload_n, "third.k": t.spring_n_per_mm * 1e3,
                     "third.d_engage": ws / t.motion_ratio + t.gap_mm * MM, "third.d_bump": tbs,
                     "third.e1": te[0], "third.e2": te[1], "third.e3": te[2], "third.e4": te[3]})
        if t.damper is not None:
            vals.update({f"third.damper_{n}": v for n, v in zip(DAMPER_FIELDS, t.damper.si())})
        vals["third.inerter"] = t.inerter_kg
        heave_wheel = t.inerter_kg / t.motion_ratio ** 2
    else:
        heave_wheel = 0.0
    mr_static = 1.0 / motion_ratio_map(ws, c.unit.motion_ratio.deflection_table())[1]
    vals["inerter_wheel"] = 2 * c.inerter_kg / mr_static ** 2 + heave_wheel
    vals["inerter_tabled"] = float(c.inerter_kg > 0 and not c.unit.motion_ratio.is_constant)
    for name, v in zip(DAMPER.names, c.damper.si()):
        vals["damper." + name] = v
    k0, t2, t3, t7, t8 = c.tyre.si()
    vals.update({"tyre.k0": k0, "tyre.t2": t2, "tyre.t3": t3, "tyre.t7": t7, "tyre.t8": t8,
                 "tyre.c": c.tyre.damping_n_s_per_mm * 1e3, "m_unsprung": c.unsprung_kg, "rh_static": rhs_m,
                 "w_static": ws, "dr_static": static_tyre_n / k0, "f_static": fs, "f_tyre_static": static_tyre_n,
                 "rh_ref": rhref_m, "inerter": c.inerter_kg, "inerter_c": c.inerter_damping_n_s_per_mm * 1e3})
    return vals


def _lag(unsteady) -> tuple[float, float]:
    """The aero lag's time constant [s] or convective lengths (k in tau = k L / V); both 0: no lag."""
    if unsteady is None:
        return 0.0, 0.0
    if unsteady.time_constant_s is not None:
        return unsteady.time_constant_s, 0.0
    return 0.0, unsteady.convective_lengths


def sprung_mass_kg(m) -> float:
    """A half car's sprung mass [kg] from its mass section: the total less four unsprung corners."""
    return m.total_kg - 2 * m.unsprung_front_kg - 2 * m.unsprung_rear_kg


def body_alone(ms_kg: float, inertia_kg_m2: float, md_kg: float, x_m: float) -> tuple[float, float]:
    """The body that moves on its own beside a mass damper of ``md_kg`` at ``x_m`` from the sprung
    CG: its mass and its pitch inertia about its own CG (parallel axes: I - m x^2 - m^2 x^2 / (ms - m))."""
    body = ms_kg - md_kg
    return body, inertia_kg_m2 - md_kg * x_m ** 2 * (1 + md_kg / body)


def _mass_damper_values(setup) -> dict:
    """The BODY fields of a setup's tuned mass damper: its mass, spring and damping from its own
    natural frequency and damping ratio, its place (none: all 0)."""
    md = setup.mass_damper
    if md is None or md.mass_kg == 0:
        return {"md_mass": 0.0, "md_k": 0.0, "md_c": 0.0, "md_x": 0.0}
    omega = 2 * np.pi * md.frequency_hz
    return {"md_mass": md.mass_kg, "md_k": md.mass_kg * omega ** 2, "md_c": 2 * md.damping_ratio * md.mass_kg * omega,
            "md_x": md.x_from_cg_m}


def _layout(model: Layout, setups: list) -> Layout:
    """A batch's layout: with a mass damper's states when any of its setups has the section."""
    return model.with_mass_damper() if any(s.mass_damper is not None for s in setups) else model


def _wing_values(s: HalfCarSetup, maps: Maps) -> dict:
    """The setup's wing deltas beyond the maps' (0 where its wings are the maps' own)."""
    own = wings_absolute(s.aero.wings)
    return {f"{'bal' if q == 'balance' else q}_wing": own[q] - maps.wings.get(q, 0.0) for q in own}


def batch(setups: list[HalfCarSetup], maps: Maps) -> CarBatch:
    """Half cars sharing one set of fitted aero maps (:func:`fit_maps`) as one batch."""
    corner = np.zeros((len(setups), 2), CORNER)
    body = np.zeros(len(setups), BODY)
    dtab = np.zeros((len(setups), 2, 2 * W_GRID_N))
    for b, s in enumerate(setups):
        hc = half_car(s)
        m = s.mass
        L = s.wheelbase_m
        tyre_f, tyre_r = static_tyre_loads_n(s)
        rh = s.static_ride_height_mm
        dec = s.aero.decay
        if dec is not None and dec.reference != "static":
            ref_f, ref_r = dec.reference.front_mm * MM, dec.reference.rear_mm * MM
        else:
            ref_f, ref_r = rh.front * MM, rh.rear * MM
        for axle, (c, tload, rhs, ref) in enumerate(((hc.front, tyre_f, rh.front, ref_f),
                                                     (hc.rear, tyre_r, rh.rear, ref_r))):
            dtab[b, axle] = c.unit.motion_ratio.deflection_table()
            _put(corner, (b, axle), _corner_values(c, tload, rhs * MM, ref, ("suspension", AXLES[axle])))
        ms = sprung_mass_kg(m)
        sprung_f = 2 * corner[b, 0]["f_static"] / G
        a = L * (1 - sprung_f / ms)
        tau, kconv = _lag(s.aero.unsteady)
        _put(body, b, dict(m_sprung=ms, a=a, b=L - a, wheelbase=L, i_pitch=m.sprung_pitch_inertia_kg_m2,
                           h_cg=m.cg_height_m, m_total=m.total_kg, seat=m.driver_seat_ahead_of_cg_m,
                           rho=s.conditions.air_density_kg_m3, h_drag=s.aero.drag_height_m,
                           inv_decay=(1.0 / dec.exponent if dec is not None else 0.0), lag_time=tau,
                           lag_length=kconv * s.aero.floor_length_m,
                           k_plank=s.plank.contact_stiffness_n_per_mm * 1e3,
                           c_plank=s.plank.contact_damping_n_s_per_mm * 1e3,
                           czs_scale=s.aero.correlation.czs_scale, cds_scale=s.aero.correlation.cds_scale,
                           bal_shift=s.aero.correlation.balance_shift_pct / 100.0, **_mass_damper_values(s),
                           **_wing_values(s, maps)))
    return CarBatch(_layout(HALF, setups), corner, body, dtab, list(setups), maps=maps)


def static_tyre_loads_n(setup: HalfCarSetup) -> tuple[float, float]:
    """Static load on each front and each rear tyre [N]."""
    m = setup.mass
    w = m.total_kg * G
    return 0.5 * w * m.front_axle_share, 0.5 * w * (1 - m.front_axle_share)


def static_problems(setup) -> list[tuple[tuple, str]]:
    """What makes a validated setup impossible before any solve, each with the key at fault: a
    corner whose static load cannot be carried, a tyre with no positive stiffness at some speed
    up to the fastest the setup asks for."""
    problems = []
    v_top = max([setup.top_speed_kph] + [v for v in (setup.manoeuvre.from_kph, setup.manoeuvre.to_kph,
                                                     setup.manoeuvre.speed_kph) if v is not None]) / 3.6
    if isinstance(setup, HalfCarSetup):
        hc = half_car(setup)
        corners = [(c, load, ("suspension", axle), ("tyres", axle))
                   for c, load, axle in zip((hc.front, hc.rear), static_tyre_loads_n(setup), AXLES)]
    else:
        c = _corner(setup.suspension, setup.tyre, setup.mass.unsprung_kg)
        corners = [(c, (setup.mass.sprung_kg + setup.mass.unsprung_kg) * G, ("suspension",), ("tyre",))]
    tyre_cfgs = (setup.tyres.front, setup.tyres.rear) if isinstance(setup, HalfCarSetup) else (setup.tyre,)
    for (c, load, key, tkey), tyre_cfg in zip(corners, tyre_cfgs):
        if tyre_cfg.t is not None:  # the law's coefficients are at fault (a constant stiffness is positive)
            tkey = tkey + ("t",)
        k0, t2, t3, _, _ = c.tyre.si()
        v = np.linspace(0.0, v_top, 601)
        soft = getattr(tyre_rate, "py_func", tyre_rate)(v, k0, t2, t3) <= 0  # the law's source, on an array
        if soft.any():
            bad = v[soft][0] * 3.6
            problems.append((tkey, f"the tyre's radial stiffness (Eq. 15) is not positive at {bad:.0f} kph: "
                                   "check t1..t5, pressure_bar and camber_deg"))
            continue
        try:
            _static_corner(c, load, key)
        except InputError as exc:
            problems.append((exc.key, str(exc)))
    problems += _mass_damper_problems(setup)
    return problems


RK4_ROOT_STEP = 2.0  # |h lambda| a device's own fastest root may reach (RK4 is stable to about 2.8)


def _mass_damper_problems(setup) -> list[tuple[tuple, str]]:
    """A mass damper is part of the sprung mass and its pitch inertia: what is left for the body
    must be a positive mass with a positive inertia about its own centre of gravity."""
    md = setup.mass_damper
    if md is None:
        return []
    if isinstance(setup, HalfCarSetup):
        ms, inertia = sprung_mass_kg(setup.mass), setup.mass.sprung_pitch_inertia_kg_m2
    else:
        ms, inertia = setup.mass.sprung_kg, 0.0
        if md.x_from_cg_m != 0:
            return [(("mass_damper", "x_from_cg_m"), "a quarter car has no pitch: its mass damper sits on the sprung "
                                                     "mass (x_from_cg_m 0)")]
    if md.mass_kg >= ms:
        return [(("mass_damper", "mass_kg"), f"the mass damper ({md.mass_kg:g} kg) is part of the sprung mass "
                                             f"({ms:.1f} kg) and must be lighter than it")]
    body, own = body_alone(ms, inertia, md.mass_kg, md.x_from_cg_m)
    if isinstance(setup, HalfCarSetup) and own <= 0:
        return [(("mass_damper", "x_from_cg_m"), f"a {md.mass_kg:g} kg mass damper {md.x_from_cg_m:g} m from the "
                                                 f"centre of gravity holds more than the sprung pitch inertia "
                                                 f"({inertia:g} kg m^2): bring it nearer the CG or check "
                                                 "mass.sprung_pitch_inertia_kg_m2")]
    if md.mass_kg == 0:
        return []
    # the damper's own fastest root must be one RK4 integrates at the setup's step (|h lambda| <~ 2.8):
    # its travel relative to the body moves against the damper's mass and the body's in series
    # (heave and, off the CG, pitch), so a light body quickens it
    heave, pitch = md.mass_kg / body, (md.mass_kg * md.x_from_cg_m ** 2 / own if own > 0 else 0.0)
    quicken = 1 + heave + pitch
    omega = 2 * np.pi * md.frequency_hz * np.sqrt(quicken)
    zeta = md.damping_ratio * np.sqrt(quicken)
    root = omega * max(1.0, zeta + np.sqrt(max(zeta ** 2 - 1.0, 0.0)))  # |lambda| of the fastest root
    step = setup.integration.step_s
    if root * step > RK4_ROOT_STEP:
        # the key at fault: a place that leaves the body little pitch inertia, a mass that leaves it
        # light, an overdamped damper, else its frequency
        key = ("x_from_cg_m" if pitch > heave else "mass_kg") if quicken > 2 else \
            "damping_ratio" if zeta > 1 else "frequency_hz"
        return [(("mass_damper", key), f"a {md.mass_kg:g} kg mass damper at {md.frequency_hz:g} Hz with "
                                  f"damping ratio {md.damping_ratio:g} on a {body:.0f} kg body moves on a time scale of "
                                  f"{1e3 / root:.3g} ms, too fast for the time domain's step of {step * 1e3:g} ms: "
                                  f"lower its frequency, damping or mass"
                                  + (", bring it nearer the CG" if key == "x_from_cg_m" else "")
                                  + ", or set integration.step_s to "
                                  f"{RK4_ROOT_STEP / root:.2g} s or less")]
    return []


def with_static_heights(setup: HalfCarSetup, front_mm: float, rear_mm: float) -> HalfCarSetup:
    """The same setup at other static ride heights (decay reference follows if it is 'static')."""
    rh = setup.static_ride_height_mm.model_copy(update={"front": front_mm, "rear": rear_mm})
    return setup.model_copy(update={"static_ride_height_mm": rh})


def quarter_batch(setups: list[QuarterCarSetup], floor_points: tuple) -> CarBatch:
    """Quarter cars sharing one floor map (``floor_points``: its ride heights [mm] and CzS [m^2], as
    ``ridecalc.input.aerodata.floor`` reads them) as one batch: one corner each."""
    rh, cz = floor_points
    floor = aero.FloorCurve.from_points(rh, cz)
    corner = np.zeros((len(setups), 1), CORNER)
    body = np.zeros(len(setups), BODY)
    dtab = np.zeros((len(setups), 1, 2 * W_GRID_N))
    for b, s in enumerate(setups):
        check_domain(s, (rh[0], rh[-1]) * 2, f"{setups[0].aero.floor.file}: aero.floor")
        c = _corner(s.suspension, s.tyre, s.mass.unsprung_kg)
        dtab[b, 0] = c.unit.motion_ratio.deflection_table()
        # the corner carries the whole sprung mass (its "wheel" is the quarter car's one wheel)
        tyre_static = (s.mass.sprung_kg + s.mass.unsprung_kg) * G
        rhs = s.static_ride_height_mm * MM
        _put(corner, (b, 0), _corner_values(c, tyre_static, rhs, rhs, ("suspension",)))
        tau, kconv = _lag(s.aero.unsteady)
        _put(body, b, dict(m_sprung=s.mass.sprung_kg, m_total=s.mass.sprung_kg + s.mass.unsprung_kg,
                           rho=s.conditions.air_density_kg_m3, lag_time=tau,
                           lag_length=kconv * s.aero.floor_length_m, upper_czs=s.aero.upper_czs_m2,
                           k_plank=s.plank.contact_stiffness_n_per_mm * 1e3,
                           c_plank=s.plank.contact_damping_n_s_per_mm * 1e3,
                           czs_scale=s.aero.correlation.czs_scale, cds_scale=1.0, bal_shift=0.0,
                           **_mass_damper_values(s)))
    return CarBatch(_layout(QUARTER, setups), corner, body, dtab, list(setups), floor=floor)


WHY_HALF = {  # what a quarter car lacks for each command that needs a half car
    "lap": "the lap needs the car's drag and its front and rear loads, and a quarter car has one ride height, "
           "a floor's downforce and no drag",
    "sweep": "the sweep's grid is front x rear static heights and its rule holds the balance, which a quarter "
             "car (one ride height, no balance) has not; vary its static_ride_height_mm with a study of a half car",
    "optimise": "the rule holds the balance, which a quarter car has not",
    "target": "a target is a front and rear dynamic height or a balance",
    "calibrate": "the calibration fits front and rear ride heights",
}


def require_half(setup, command: str) -> HalfCarSetup:
    """The setup itself if it is a half car; otherwise a clear error naming the command and why."""
    if not isinstance(setup, HalfCarSetup):
        why = WHY_HALF.get(command.split()[0])
        raise InputError(f"{command} needs a half-car setup (with aero maps); {setup.name!r} is a quarter car"
                         + (f": {why}" if why else ""))
    return setup
