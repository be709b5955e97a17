"""Car and setup files: load, merge, validate.

A setup names its car (``car: gp2_car.yaml``, relative to the setup file) and overrides any car key
by the same path; a setup may also be complete on its own. Every key carries its unit. Validation
reports all problems of a file at once, each as ``file:line: dotted.key: what was expected (found
...)``. Paths to map and trace files are resolved relative to the file that names them.
"""

from __future__ import annotations

import difflib
import os
import unicodedata
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from ridecalc.errors import InputError
from ridecalc.input.yamlio import Locations, deep_merge, load_yaml

MAX_KPH = 600.0                # any speed, in a file or an option
DEFAULT_MARGIN_KPH = 10.0      # the rule's onset margin over the top speed, unless told otherwise
MAX_DURATION_S = 3600.0        # one time-domain run
MAX_SPEED_POINTS = 10_000      # speeds of one solve or stability run
MIN_DURATION_S = 1.0           # a time-domain run: a few cycles of the slowest mode and its filters
MAX_TIME_STEPS = 20_000_000    # integration steps of one run (duration / step_s)


def num(*, gt: float | None = None, ge: float | None = None, lt: float | None = None, le: float | None = None):
    """A finite number (never a boolean, a string, NaN or infinity) within the given bounds."""
    return Annotated[float, Field(strict=True, allow_inf_nan=False, gt=gt, ge=ge, lt=lt, le=le)]


def whole(*, ge: int | None = None, le: int | None = None):
    """A whole number (never a boolean) within the given bounds."""
    return Annotated[int, Field(strict=True, ge=ge, le=le)]


# Bounds are physical plausibility limits, wide enough for any real car, narrow enough that a typo
# (a missing decimal point, a unit slip of 1e3) or an overflow is caught with the key named.
BIG = 1e7
Real = num(ge=-BIG, le=BIG)
Pos = num(gt=0, le=BIG)
NonNeg = num(ge=0, le=BIG)
Kph = num(ge=0, le=MAX_KPH)
PosKph = num(gt=0, le=MAX_KPH)
Mm = num(ge=-500, le=500)
# the rule's figures (ridecalc.input.rule): their bounds, here once for the sweep: section and the options
MarginKph = num(ge=-MAX_KPH, le=MAX_KPH)
RhToleranceMm = num(ge=0, le=50)
BalanceTolerancePct = num(ge=0, le=100)
ClearanceMm = num(ge=-50, le=100)
MaxRisk = num(ge=0, le=1)  # a probability of porpoising below top speed + margin


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --- aero -------------------------------------------------------------------------------------
class RunColumns(_Model):
    """Which columns of a run list (a CFD or rig export in its own names) hold what."""

    frh: str
    rrh: str
    value: str


class MapRef(_Model):
    file: str
    values: Literal["absolute", "percent_of_reference", "delta_points", "coefficient"] = "absolute"
    reference_m2: num(gt=0, le=100) | None = None
    reference_front_pct: num(ge=0, le=100) | None = None
    reference_area_m2: num(gt=0, le=100) | None = None   # values: coefficient (CzS = C x area)
    columns: RunColumns | None = None                   # a run list: its own column names
    ride_height_unit: Literal["mm", "m"] = "mm"


class AxleColumns(_Model):
    frh: str
    rrh: str
    front: str
    rear: str


class AxleRunList(_Model):
    """Front and rear downforce coefficients (or m^2) per run: CzS = front + rear, balance =
    front / (front + rear), instead of a CzS map and a balance map."""

    file: str
    columns: AxleColumns
    ride_height_unit: Literal["mm", "m"] = "mm"
    values: Literal["absolute", "coefficient"] = "absolute"
    reference_area_m2: num(gt=0, le=100) | None = None


class AerRef(_Model):
    """A VI-grade/Adams .aer map: front and rear downforce and drag tables over FRH x RRH, with
    their reference speed and density (CzS, CdS and balance follow)."""

    file: str


class WingDelta(_Model):
    """One map quantity's Eq. 3 term (the form of 0.9 and before, still read as it was): delta =
    b1 alpha^2 + b2 alpha + b3 + c, alpha its ``angle_deg``, in the quantity's absolute unit. One
    wing is one entry of :class:`Wing` with a term per quantity it moves and one angle."""

    quantity: Literal["czs", "cds", "balance"]
    angle_deg: num(ge=-90, le=90) = 0.0
    b: Annotated[list[Real], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    c: Real = 0.0


class Eq3(_Model):
    """Eq. 3's coefficients for one quantity: delta = b1 a^2 + b2 a + b3 + c (CzS, CdS in m^2; the
    balance in %-points), a the wing's angle change from the maps' (its ``reference_angle_deg``)."""

    b: Annotated[list[Real], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    c: Real = 0.0


class Wing(_Model):
    """A wing (or a flap) the engineer turns: one angle for everything it moves. ``reference_angle_deg``
    is the angle the aero maps were made at (there every term but b3 + c is nought)."""

    name: Annotated[str, Field(min_length=1, max_length=40)]
    angle_deg: num(ge=-90, le=90)
    reference_angle_deg: num(ge=-90, le=90)  # required: a wing at 12 deg adds nothing only if the maps' is 12
    czs: Eq3 | None = None
    cds: Eq3 | None = None
    balance: Eq3 | None = None

    @model_validator(mode="after")
    def _moves_something(self):
        if self.czs is None and self.cds is None and self.balance is None:
            raise ValueError("a wing moves at least one of czs, cds, balance (each {b: [b1, b2, b3], c})")
        return self

    def term(self, quantity: str):
        return getattr(self, quantity)

    @property
    def alpha_deg(self) -> float:
        return self.angle_deg - self.reference_angle_deg


def _wing_entry(v):
    """A wing entry's form: a one-quantity term (``quantity:``) or a wing (``name:``)."""
    return "term" if isinstance(v, dict) and "quantity" in v or isinstance(v, WingDelta) else "wing"


class DecayReference(_Model):
    front_mm: num(gt=0, le=500)
    rear_mm: num(gt=0, le=500)


class Decay(_Model):
    """Eqs. 16-19: each axle's downforce times (RH / RH_ref)^(1/exponent) below RH_ref."""

    exponent: num(ge=1, le=100) = 7.0  # the paper's a = 7; below 1 the loss would outrun the height, past 100 none
    reference: Literal["static"] | DecayReference = "static"


class Unsteady(_Model):
    time_constant_s: num(gt=0, le=1) | None = None      # a floor's lag is tens of milliseconds
    convective_lengths: num(gt=0, le=100) | None = None

    @model_validator(mode="after")
    def _one_of(self):
        if (self.time_constant_s is None) == (self.convective_lengths is None):
            raise ValueError("give exactly one of time_constant_s or convective_lengths")
        return self


class RbfFit(_Model):
    """scipy's RBF interpolator over scattered points (fit: rbf): a scale-free kernel and the
    smoothing on ride heights scaled to the unit square (0 interpolates every point, noise too)."""

    kernel: Literal["thin_plate_spline", "cubic", "quintic", "linear"] = "thin_plate_spline"
    smoothing: num(ge=0, le=1000) = 0.1


class Correlation(_Model):
    """The maps' correlation to the track (applied after every other map transform, the wings'
    included): CzS and CdS multiplied, points of front balance added, everywhere."""

    czs_scale: num(gt=0, le=10) = 1.0
    cds_scale: num(gt=0, le=10) = 1.0
    balance_shift_pct: num(ge=-50, le=50) = 0.0


class FloorCorrelation(_Model):
    """A floor map's correlation: its CzS multiplied everywhere."""

    czs_scale: num(gt=0, le=10) = 1.0


class HalfCarAero(_Model):
    czs: MapRef | None = None
    cds: MapRef | None = None
    balance: MapRef | None = None
    axles: AxleRunList | None = None
    aer: AerRef | None = None
    fit: Literal["polynomial", "cubic", "linear", "rbf"] = "polynomial"
    rbf: RbfFit = RbfFit()
    drag_height_m: num(ge=0, le=5) = 0.0
    floor_length_m: num(gt=0, le=20) = 2.5
    decay: Decay | None = None
    unsteady: Unsteady | None = None
    wings: list[Annotated[Union[Annotated[WingDelta, Tag("term")], Annotated[Wing, Tag("wing")]],
                          Discriminator(_wing_entry)]] = []
    correlation: Correlation = Correlation()

    @field_validator("wings")
    @classmethod
    def _wing_names_once(cls, wings):
        names = [w.name for w in wings if hasattr(w, "name")]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"each wing's name once (found {', '.join(twice)} twice): one wing, one entry")
        return wings

    @model_validator(mode="after")
    def _one_way(self):
        if self.aer is not None:
            if any(m is not None for m in (self.czs, self.cds, self.balance, self.axles)):
                raise ValueError("an aer file gives all three maps: set czs, cds and balance to null (and no "
                                 "axles) over a car file's maps")
            return self
        if self.cds is None:
            raise ValueError("give a cds map (or an aer file, which holds drag too)")
        if self.axles is not None and (self.czs is not None or self.balance is not None):
            raise ValueError("give either axles (front and rear coefficients) or czs and balance, not both "
                             "(set czs: null and balance: null over a car file's maps)")
        if self.axles is None and (self.czs is None or self.balance is None):
            raise ValueError("give czs and balance maps, or axles (front and rear coefficients per run)")
        return self


# --- suspension and tyres ---------------------------------------------------------------------
class BumpStopCfg(_Model):
    gap_mm: Mm
    coefficients: Annotated[list[NonNeg], Field(min_length=1, max_length=4)]


class DamperCfg(_Model):
    bump_n_s_per_mm: NonNeg
    rebound_n_s_per_mm: NonNeg
    knee_mm_per_s: num(gt=0, le=1e5) | None = None
    bump_high_n_s_per_mm: NonNeg | None = None
    rebound_high_n_s_per_mm: NonNeg | None = None
    multiplier: num(ge=0, le=100) = 1.0


Ratio = num(ge=0.1, le=10)
MotionRatioCfg = Union[Ratio, Annotated[list[Annotated[list[num(ge=-50, le=150)], Field(min_length=2, max_length=2)]],
                                        Field(min_length=2, max_length=1000)]]


Inertance = num(ge=0, le=1e5)  # kg, at the element: a real inerter is 0-1000 kg


class ThirdElementCfg(_Model):
    spring_n_per_mm: NonNeg = 0.0       # none: a third element for its heave damper or inerter alone
    motion_ratio: Ratio = 1.0
    preload_n: NonNeg = 0.0
    gap_mm: Mm = 0.0
    bump_stop: BumpStopCfg | None = None
    damper: DamperCfg | None = None   # a heave damper on the third element's travel (always connected)
    inerter_kg: Inertance = 0.0       # a heave inerter on the same travel (inertance at the element)


class UnitCfg(_Model):
    spring_n_per_mm: Pos
    motion_ratio: MotionRatioCfg = 1.0
    spring_preload_n: NonNeg = 0.0
    gas_preload_n: NonNeg = 0.0
    bump_stop: BumpStopCfg | None = None
    damper: DamperCfg = DamperCfg(bump_n_s_per_mm=0.0, rebound_n_s_per_mm=0.0)
    third_element: ThirdElementCfg | None = None
    droop_stop_n_per_mm: Pos = 1.0e4
    inerter_kg: Inertance = 0.0                  # an inerter beside the spring: inertance at the spring
    inerter_damping_n_s_per_mm: NonNeg = 0.0     # its parasitic damping, at the spring

    @field_validator("motion_ratio")
    @classmethod
    def _table(cls, v):
        if isinstance(v, list):
            w = [row[0] for row in v]
            if any(b <= a for a, b in zip(w, w[1:])):
                raise ValueError("motion-ratio table: wheel travel must increase row by row")
            if any(not 0.1 <= row[1] <= 10 for row in v):
                raise ValueError("motion-ratio table: every motion ratio must be between 0.1 and 10")
        return v


class TyreCfg(_Model):
    radius_m: num(gt=0, le=3) = 0.33
    pressure_bar: num(ge=0, le=20) = 0.0
    camber_deg: num(ge=-30, le=30) = 0.0
    t: Annotated[list[Real], Field(min_length=8, max_length=8)] | None = None
    vertical_stiffness_n_per_mm: Pos | None = None
    damping_n_s_per_mm: NonNeg = 0.0

    @model_validator(mode="after")
    def _one_of(self):
        if (self.t is None) == (self.vertical_stiffness_n_per_mm is None):
            raise ValueError("give exactly one of t (Eq. 15 coefficients) or vertical_stiffness_n_per_mm")
        return self


class Axles(_Model):
    front: UnitCfg
    rear: UnitCfg


class TyrePair(_Model):
    front: TyreCfg
    rear: TyreCfg


class HalfCarMass(_Model):
    total_kg: num(gt=0, le=1e5)
    front_axle_share: num(gt=0, lt=1)
    unsprung_front_kg: num(gt=0, le=1e4)
    unsprung_rear_kg: num(gt=0, le=1e4)
    cg_height_m: num(ge=0, le=5)
    sprung_pitch_inertia_kg_m2: num(gt=0, le=1e6)
    driver_seat_ahead_of_cg_m: num(ge=-3, le=3) = 0.0  # where the driver metrics are taken


class PlankCfg(_Model):
    contact_stiffness_n_per_mm: Pos = 2000.0
    contact_damping_n_s_per_mm: NonNeg = 5.0


# --- setup-only sections ----------------------------------------------------------------------
class FrontRear(_Model):
    front: Real
    rear: Real


class Conditions(_Model):
    air_density_kg_m3: num(gt=0.5, lt=2.0) = 1.2


Channel = Annotated[str, Field(min_length=1, max_length=200)]


class Manoeuvre(_Model):
    """A ramp, a constant speed, a ``time_s, speed_kph`` CSV, or a logger export (``log``: MoTeC or
    AiM CSV) read by channel name, with the logged ride heights to compare the model with."""

    type: Literal["ramp", "constant", "csv", "log"] = "ramp"
    from_kph: Kph | None = None
    to_kph: Kph | None = None
    speed_kph: Kph | None = None
    duration_s: num(ge=MIN_DURATION_S, le=MAX_DURATION_S) | None = None
    file: str | None = None
    speed: Channel | None = None       # log: channel names
    time: Channel | None = None
    distance: Channel | None = None
    frh: Channel | None = None
    rrh: Channel | None = None
    frh_offset_mm: num(ge=-100, le=100) = 0.0   # log: what the logger reads above the model's ride height
    rrh_offset_mm: num(ge=-100, le=100) = 0.0

    @model_validator(mode="after")
    def _complete(self):
        if self.time is not None and self.distance is not None:
            raise ValueError("give a log's time channel or its distance channel, not both")
        need = {"ramp": ("from_kph", "to_kph", "duration_s"), "constant": ("speed_kph", "duration_s"),
                "csv": ("file",), "log": ("file", "speed")}[self.type]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"a {self.type} manoeuvre needs {', '.join(missing)}")
        return self


class Bump(_Model):
    height_mm: num(ge=-200, le=200)
    length_m: num(gt=0, le=1e4)
    at_s: num(ge=0, le=MAX_DURATION_S) | None = None
    at_m: num(ge=0, le=1e6) | None = None

    @model_validator(mode="after")
    def _where(self):
        if (self.at_s is None) == (self.at_m is None):
            raise ValueError("give exactly one of at_s or at_m")
        return self


class Roughness(_Model):
    """ISO 8608 random profile; ``scale`` multiplies the class's amplitude (the PSD by scale^2).

    The default, class A at scale 0.025, is the light track roughness calibrated in the README.
    """

    iso8608_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] | None = "A"
    gd_n0_m3: num(gt=0, le=1) | None = None
    scale: num(ge=0, le=1000) = 0.025
    seed: whole(ge=0, le=2**32 - 1) = 1
    seeds: whole(ge=1, le=100) = 5


class Road(_Model):
    """Flat plus bumps, a profile file, and roughness (on by default; ``roughness: null`` turns it off)."""

    bumps: list[Bump] = []
    file: str | None = None
    roughness: Roughness | None = Roughness()


class Porpoising(_Model):
    rh_pp_mm: num(gt=0, le=1000) = 2.0
    pitch_pp_deg: num(gt=0, le=90) = 0.1
    accel_g: num(gt=0, le=100) = 0.2
    cycles: whole(ge=1, le=1000) = 3
    decay_pct_per_cycle: num(gt=0, lt=100) = 5.0


class SweepCfg(_Model):
    front_mm: Annotated[list[Mm], Field(min_length=3, max_length=3)] = [-4, 12, 2]
    rear_mm: Annotated[list[Mm], Field(min_length=3, max_length=3)] = [-8, 24, 4]
    absolute: Annotated[bool, Field(strict=True)] = False
    reference_speeds_kph: Annotated[list[PosKph], Field(min_length=1, max_length=100)] = [150.0, 250.0]
    balance_tolerance_pct: BalanceTolerancePct = 1.0
    margin_kph: MarginKph = DEFAULT_MARGIN_KPH  # an onset must clear the top speed by this
    rh_tolerance_mm: RhToleranceMm = 1.0  # ... with both static heights this far either way
    min_clearance_mm: ClearanceMm = 0.0   # the floor above this (0: no plank contact)
    max_risk: MaxRisk | None = None  # with an uncertainty: section, the pick's risk at most this (None: off)


class Integration(_Model):
    step_s: num(ge=1e-5, le=0.01) = 0.001
    output_step_s: num(gt=0, le=1) = 0.005  # default: the larger of 0.005 s and step_s

    @model_validator(mode="after")
    def _output_step(self):
        if "output_step_s" not in self.model_fields_set:
            object.__setattr__(self, "output_step_s", max(0.005, self.step_s))
        return self


class MassDamperCfg(_Model):
    """A tuned mass damper on the body: a mass on its own spring and damper, tuned by the mass's own
    natural frequency and damping ratio; part of the sprung mass and its pitch inertia (a point
    mass ``x_from_cg_m`` ahead of the sprung centre of gravity; a quarter car: 0)."""

    mass_kg: num(ge=0, le=1e4)
    frequency_hz: num(gt=0, le=200)
    damping_ratio: num(ge=0, le=10)
    x_from_cg_m: num(ge=-10, le=10) = 0.0


class Spread(_Model):
    """One key's uncertainty: a normal of standard deviation ``sd`` (in the key's unit) or ``sd_pct``
    (% of the key's value), or a uniform of half-width ``tolerance`` (the key's unit); exactly one."""

    sd: num(gt=0, le=BIG) | None = None
    sd_pct: num(gt=0, le=100) | None = None
    tolerance: num(gt=0, le=BIG) | None = None

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("sd", "sd_pct", "tolerance") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("expected exactly one of sd, sd_pct, tolerance" + (f" (found {', '.join(given)})" if given else ""))
        return self


MAX_UNCERTAIN_KEYS = 50


class CorrelatedGroup(_Model):
    """Keys whose normal errors are correlated: their ``covariance`` (in the keys' units, squared),
    symmetric positive definite, one row per key in the order of ``keys`` (as ``calibrate`` fits them)."""

    keys: Annotated[list[Annotated[str, Field(min_length=1, max_length=200)]], Field(min_length=1, max_length=MAX_UNCERTAIN_KEYS)]
    covariance: list[list[Real]]

    @model_validator(mode="after")
    def _spd(self):
        import numpy as np

        n = len(self.keys)
        twice = sorted({k for k in self.keys if self.keys.count(k) > 1})
        if twice:
            raise ValueError(f"keys named twice: {', '.join(twice)}")
        c = self.covariance
        if len(c) != n or any(len(row) != n for row in c):
            raise ValueError(f"covariance: expected {n} rows of {n} numbers (one per key)")
        a = np.asarray(c, float)
        if not np.allclose(a, a.T, rtol=1e-9, atol=0.0):
            raise ValueError("covariance: not symmetric")
        if np.linalg.eigvalsh(a).min() <= 0:
            raise ValueError("covariance: not positive definite")
        return self


class Uncertainty(_Model):
    """``uncertainty:`` in a setup or car: dotted setup keys, each with its :class:`Spread`
    (``static_ride_height_mm.front: {tolerance: 0.5}``), and correlated ``groups`` of normals."""

    model_config = ConfigDict(extra="allow", frozen=True)
    __pydantic_extra__: dict[Annotated[str, Field(min_length=1, max_length=200)], Spread]
    groups: Annotated[list[CorrelatedGroup], Field(max_length=MAX_UNCERTAIN_KEYS)] = []

    @property
    def spreads(self) -> dict:
        """The keys of single distributions: {dotted key: Spread}."""
        return dict(self.__pydantic_extra__ or {})

    @model_validator(mode="after")
    def _once(self):
        named = list(self.spreads) + [k for g in self.groups for k in g.keys]
        twice = sorted(k for k, n in Counter(named).items() if n > 1)
        if twice:
            raise ValueError(f"a key has one distribution (named more than once: {', '.join(twice)})")
        if not named:
            raise ValueError("expected at least one key")
        if len(named) > MAX_UNCERTAIN_KEYS:
            raise ValueError(f"at most {MAX_UNCERTAIN_KEYS} keys (found {len(named)})")
        return self


class _Common(_Model):
    name: str = "unnamed"
    car: str | None = None
    conditions: Conditions = Conditions()
    top_speed_kph: PosKph = 290.0
    speeds_kph: list[Kph] | None = None
    manoeuvre: Manoeuvre = Manoeuvre(type="ramp", from_kph=150, to_kph=300, duration_s=20)  # see _reach
    road: Road = Road(roughness=Roughness())
    porpoising: Porpoising = Porpoising()
    sweep: SweepCfg = SweepCfg()
    integration: Integration = Integration()
    description: str = ""
    # named sets of key overrides (fuel loads, plank wear): see ridecalc.analysis.scenarios
    scenarios: dict[Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_-]{0,39}$")], dict[str, Any]] = {}
    mass_damper: MassDamperCfg | None = None  # a tuned mass damper on the body (within the sprung mass)
    uncertainty: Uncertainty | None = None  # what is known of the keys only roughly: ridecalc risk

    @model_validator(mode="after")
    def _reach(self):
        """Without a manoeuvre of its own, a setup's straight-line ramp reaches its top speed plus the
        sweep's default margin, so that every verdict covers the car's whole speed range."""
        if "manoeuvre" not in self.model_fields_set:
            to_kph = min(self.top_speed_kph + max(self.sweep.margin_kph, 0.0), MAX_KPH)
            object.__setattr__(self, "manoeuvre", default_manoeuvre(to_kph))
        return self


RAMP_KPH_PER_S = 7.5        # the default ramp's rate: 150 to 300 kph in 20 s, as the paper's straight


def default_manoeuvre(to_kph: float) -> Manoeuvre:
    """The default straight-line ramp up to ``to_kph``: from 150 kph (or half of ``to_kph``) at 7.5 kph/s."""
    start = min(150.0, 0.5 * to_kph)
    return Manoeuvre(type="ramp", from_kph=start, to_kph=to_kph, duration_s=(to_kph - start) / RAMP_KPH_PER_S)


class TrackRef(_Model):
    file: str
    sectors: whole(ge=1, le=50) = 3


class LapCfg(_Model):
    """The point-mass lap's car keys (GP2-like defaults: 612 hp, calibrated on setup #1 at Sakhir)
    and the track (a race line or a curvature CSV)."""

    power_kw: num(gt=0, le=5000) = 456.0
    drivetrain_efficiency: num(gt=0, le=1) = 0.90
    tyre_grip: num(gt=0, le=5) = 1.55
    grip_load_sensitivity: num(ge=0, lt=1) = 0.10
    braking_limit_g: num(gt=0, le=10) = 4.0
    rolling_resistance: num(ge=0, le=0.5) = 0.015
    step_m: num(ge=0.1, le=10) = 2.0  # the lap's points: 2 m is within 0.01 s of 0.25 m (README's step study)
    track: TrackRef | None = None


class Adjuster(_Model):
    """What the crew turns to change a static ride height: its name and the height per unit."""

    name: str = "mm"
    mm_per_unit: num(gt=0, le=1000) = 1.0


class Adjusters(_Model):
    front: Adjuster | None = None
    rear: Adjuster | None = None
    # the step a crew sets each key in, in the key's own unit ({dotted.key: step}); a key not named
    # takes its kind's default (ridecalc.analysis.adjust.DEFAULT_STEPS: 0.1 mm, 0.1 deg, 1 N/mm, ...)
    steps: dict[Annotated[str, Field(min_length=1, max_length=200)], num(gt=0, le=1e6)] = {}


class HalfCarSetup(_Common):
    model: Literal["half_car"] = "half_car"
    mass: HalfCarMass
    wheelbase_m: Pos
    aero: HalfCarAero
    suspension: Axles
    tyres: TyrePair
    plank: PlankCfg = PlankCfg()
    static_ride_height_mm: FrontRear
    lap: LapCfg = LapCfg()
    adjusters: Adjusters | None = None  # target: a static height's change in the crew's units


class QuarterMass(_Model):
    sprung_kg: num(gt=0, le=1e5)
    unsprung_kg: num(gt=0, le=1e4)


class FloorMap(_Model):
    file: str
    values: Literal["absolute"] = "absolute"


class QuarterAero(_Model):
    upper_czs_m2: num(ge=0, le=100) = 0.0
    floor: FloorMap
    unsteady: Unsteady | None = None
    floor_length_m: num(gt=0, le=20) = 2.5
    correlation: FloorCorrelation = FloorCorrelation()


class QuarterCarSetup(_Common):
    model: Literal["quarter_car"]
    mass: QuarterMass
    suspension: UnitCfg
    tyre: TyreCfg
    aero: QuarterAero
    plank: PlankCfg = PlankCfg()
    static_ride_height_mm: num(gt=0, lt=300)


Setup = Union[HalfCarSetup, QuarterCarSetup]

def _all_field_names() -> set[str]:
    names: set[str] = set()
    stack = [HalfCarSetup, QuarterCarSetup]
    seen = set()
    while stack:
        m = stack.pop()
        if m in seen:
            continue
        seen.add(m)
        for name, f in m.model_fields.items():
            names.add(name)
            for sub in _models_in(f.annotation):
                stack.append(sub)
    return names


def _models_in(tp) -> list[type]:
    out = []
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    for arg in getattr(tp, "__args__", ()) or ():
        out += _models_in(arg)
    meta = getattr(tp, "__metadata__", None)
    if meta is not None:
        out += _models_in(tp.__origin__)
    return out


_FIELD_NAMES = _all_field_names()


# --- loading ----------------------------------------------------------------------------------
def _resolve_files(data: Any, base: Path, path: tuple = ()) -> Any:
    """Make every ``file:`` value absolute, relative to the file that names it."""
    if isinstance(data, dict):
        return {k: (os.path.normpath(os.path.join(base, os.path.expanduser(v))) if k == "file" and isinstance(v, str)
                    else _resolve_files(v, base, path + (k,))) for k, v in data.items()}
    if isinstance(data, list):
        return [_resolve_files(v, base, path) for v in data]
    return data


def _where(locs: Locations, loc: tuple, fallback: str) -> str:
    """``file:line`` of a key path, or of its nearest parent that is given; a key missing at the
    top level is the setup's to give (``fallback`` is the setup file)."""
    path = tuple(loc)
    while path:
        if path in locs:
            f, line = locs[path]
            return f"{f}:{line}"
        path = path[:-1]
    return f"{fallback}:1"


# the top-level keys a setup gives rather than its car (a missing one is the setup file's to give)
_SETUP_KEYS = frozenset(_Common.model_fields) | {"static_ride_height_mm"}


def _missing_at(locs: Locations, loc: tuple, file: str) -> tuple[str, str]:
    """``file:line`` of the mapping that lacks the required key at ``loc``, and a note of where it was
    looked for: the mapping as first given down the ``car:`` chain (for a car's top-level key, the
    car file; for a key of a section a setup overrides, the car file's section), since every file
    over it lacks the key too. A setup's own top-level key is the setup file's."""
    first = getattr(locs, "first", locs)
    home = first.get(tuple(loc[:-1]))
    if home is None or (len(loc) == 1 and loc[0] in _SETUP_KEYS):
        return _where(locs, loc, file), ""
    f, line = home
    note = "" if os.path.normpath(f) == os.path.normpath(file) else \
        f" (looked for in {f} and in each file over it in the car: chain, up to {file})"
    return f"{f}:{line}", note


def _model_at(loc: tuple, root: type) -> type | None:
    """The pydantic model that holds the key at ``loc`` (for suggestions among its own keys)."""
    model = root
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        subs = _models_in(field.annotation)
        if not subs:
            return None
        model = subs[0]
    return model


def _format_errors(exc: ValidationError, locs: Locations, file: str, root: type) -> list[str]:
    problems = []
    for err in exc.errors(include_url=False):
        # pydantic adds the names of union branches and validators to loc: keep keys and indices
        loc = tuple(p for p in err["loc"] if isinstance(p, int) or "[" not in str(p) and "(" not in str(p))
        loc = tuple(p for p in loc if p not in ("float", "list[list[float]]", "constrained-float",
                                                "DecayReference", "str"))
        # a wing entry's form (the union's tag) is not a key of the file
        loc = tuple(p for i, p in enumerate(loc) if not (p in ("wing", "term") and i and isinstance(loc[i - 1], int)))
        dotted = ".".join(str(p) for p in loc) or "(top level)"
        where = _where(locs, loc, file)
        kind = err["type"]
        if kind == "extra_forbidden":
            key = str(loc[-1])
            owner = _model_at(loc[:-1], root)
            names = list(owner.model_fields) if owner is not None else sorted(_FIELD_NAMES)
            near = [n for n in names if n.startswith(key) and key] or difflib.get_close_matches(key, names, n=1,
                                                                                                 cutoff=0.6)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            hidden = [(i, c) for i, c in enumerate(key) if not c.isprintable() or unicodedata.category(c) == "Cf"]
            if hidden:  # a character the eye cannot see: say which and where, not "did you mean" itself
                i, c = hidden[0]
                name = unicodedata.name(c, f"U+{ord(c):04X}")
                hint = (f": it holds an invisible character, U+{ord(c):04X} ({name}), after {key[:i]!r}; retype "
                        f"the key" + (f" as '{near[0]}'" if near else ""))
            msg = f"unknown key {key!r}{hint}" if hidden else f"unknown key '{key}'{hint}"
        elif kind == "missing":  # told where the mapping that lacks it lives
            where, note = _missing_at(locs, loc, file)
            msg = f"required key is missing{note}"
        elif kind == "model_type":  # a section given as something else than a mapping of keys
            found = err.get("input")
            msg = f"expected a mapping of keys (key: value, ...), found {type(found).__name__} {found!r:.60}"
        else:
            found = err.get("input")
            shown = "" if isinstance(found, (dict, list)) else f" (found {found!r})"
            msg = f"{err['msg']}{shown}"
        problems.append((where, dotted, msg))
    # a key that may take several forms fails once per form: one line, the forms joined by "or"
    grouped: dict[tuple[str, str], list[str]] = {}
    for where, dotted, msg in problems:
        msgs = grouped.setdefault((where, dotted), [])
        if msg not in msgs:
            msgs.append(msg)

    def line_of(key):
        tail = key[0].rsplit(":", 1)[-1]
        return (key[0].rsplit(":", 1)[0], int(tail) if tail.isdigit() else 0)

    return [f"{where}: {dotted}: {'; or '.join(msgs)}" for (where, dotted), msgs in
            sorted(grouped.items(), key=lambda kv: line_of(kv[0]))]


MAX_CHAIN = 20


def _load_chain(path: Path, seen: tuple[str, ...]):
    """A file merged over the file it names in ``car:`` (a car, or another setup: setup #3 is #2
    with other static heights), and so on down the chain; a file that comes back is a cycle."""
    data, locs = load_yaml(path)
    data = _resolve_files(data, path.parent)
    here = os.path.normpath(os.path.abspath(path))
    if "car" not in data:
        return data, locs
    ref = data["car"]
    if not isinstance(ref, str):
        raise InputError(f"{_where(locs, ('car',), str(path))}: car: expected a file name (found {ref!r})")
    base = path.parent / ref
    if not base.exists():
        raise InputError(f"{_where(locs, ('car',), str(path))}: car: file not found: {base}")
    key = os.path.normpath(os.path.abspath(base))
    chain = seen + (here,)
    if key in chain:
        loop = " -> ".join(os.path.relpath(p) for p in chain + (key,))
        raise InputError(f"{_where(locs, ('car',), str(path))}: car: the files name each other in a cycle: {loop}")
    if len(chain) >= MAX_CHAIN:
        raise InputError(f"{_where(locs, ('car',), str(path))}: car: more than {MAX_CHAIN} files in the chain")
    base_data, base_locs = _load_chain(base, chain)
    base_data = {k: v for k, v in base_data.items() if k != "car"}
    data, locs = deep_merge(base_data, data, base_locs, locs)
    return data, locs


@dataclass(frozen=True)
class Loaded:
    """A setup as read from its files: the validated setup, where each key was found (``locations``)
    for the messages of the checks made above this layer, the scenarios' problems (their keys
    checked against the setup's), and the file named."""

    setup: Setup
    locations: Locations
    file: str
    scenario_problems: list


def load_document(path: str | Path) -> Loaded:
    """Read a setup (and the car it names), merge, validate the schema and the checks across keys;
    raise InputError listing every problem (the element laws' checks are
    :func:`ridecalc.analysis.setups.load_setup`'s, which every command uses)."""
    from ridecalc.input import keys

    path = Path(path)
    file = str(path)
    data, locs = _load_chain(path, ())
    problems = _check_files(data, locs, file)
    if problems:
        raise InputError(f"{file}: {len(problems)} problem(s)", problems)
    quarter = data.get("model") == "quarter_car"
    cls = QuarterCarSetup if quarter else HalfCarSetup
    try:
        setup = cls.model_validate(data)
    except ValidationError as exc:
        problems = _format_errors(exc, locs, file, cls)
        raise InputError(f"{file}: {len(problems)} problem(s)", problems) from None
    check_physical(setup, locs, file)
    scenario_problems = []
    for name in setup.scenarios:  # a scenario's keys are the setup's: checked with it
        try:
            keys.scenario_changes(setup, name)
        except InputError as exc:
            scenario_problems.append(f"{_where(locs, ('scenarios', name), file)}: {exc}")
    return Loaded(setup, locs, file, scenario_problems)


def load_setup(path: str | Path) -> Setup:
    """:func:`load_document`'s setup, its scenarios' problems raised (the element laws unchecked:
    ``ridecalc.load_setup`` checks them too)."""
    loaded = load_document(path)
    if loaded.scenario_problems:
        raise InputError(f"{loaded.file}: {len(loaded.scenario_problems)} problem(s)", loaded.scenario_problems)
    return loaded.setup


def where(locs: Locations, key: tuple, file: str) -> str:
    """``file:line`` of ``key`` (a tuple of its parts) as the files of a setup give it."""
    return _where(locs, key, file)


def check_physical(setup: Setup, locs: Locations | None = None, file: str = "@") -> None:
    """Checks across keys that a field validator cannot see (an InputError listing them)."""
    locs = {} if locs is None else locs
    problems = []
    if setup.speeds_kph is not None and len(setup.speeds_kph) == 3:
        start, stop, step = setup.speeds_kph
        if step <= 0 or stop < start:
            problems.append(f"{_where(locs, ('speeds_kph',), file)}: speeds_kph: expected "
                            f"[start, stop, step] with step > 0 and stop >= start (found {setup.speeds_kph})")
        elif (stop - start) / step + 1 > MAX_SPEED_POINTS:
            problems.append(f"{_where(locs, ('speeds_kph',), file)}: speeds_kph: at most {MAX_SPEED_POINTS} "
                            f"speeds (found {int((stop - start) / step) + 1}): take a larger step")
    elif setup.speeds_kph is not None:
        problems.append(f"{_where(locs, ('speeds_kph',), file)}: speeds_kph: expected [start, stop, step] "
                        f"(found {len(setup.speeds_kph)} numbers)")
    integ = setup.integration
    if integ.output_step_s < integ.step_s:
        problems.append(f"{_where(locs, ('integration', 'output_step_s'), file)}: integration.output_step_s: "
                        f"expected at least step_s ({integ.step_s:g} s) (found {integ.output_step_s:g})")
    man = setup.manoeuvre
    if man.duration_s is not None and man.duration_s / integ.step_s > MAX_TIME_STEPS:
        problems.append(f"{_where(locs, ('integration', 'step_s'), file)}: integration.step_s: "
                        f"{man.duration_s:g} s at {integ.step_s:g} s is more than {MAX_TIME_STEPS:.0e} steps: "
                        "take a larger step or a shorter manoeuvre")
    if isinstance(setup, HalfCarSetup):
        for axle in ("front", "rear"):
            rh = getattr(setup.static_ride_height_mm, axle)
            if not 0 < rh < 300:
                problems.append(f"{_where(locs, ('static_ride_height_mm', axle), file)}: "
                                f"static_ride_height_mm.{axle}: expected 0 < mm < 300 (found {rh})")
        if setup.mass.unsprung_front_kg * 2 + setup.mass.unsprung_rear_kg * 2 >= setup.mass.total_kg:
            problems.append(f"{_where(locs, ('mass',), file)}: mass: unsprung masses exceed the total mass")
        for q, kinds in (("czs", ("absolute", "percent_of_reference", "coefficient")),
                         ("cds", ("absolute", "percent_of_reference", "coefficient")),
                         ("balance", ("absolute", "delta_points"))):
            ref = getattr(setup.aero, q)
            if ref is None:
                continue
            if ref.values not in kinds:
                problems.append(f"{_where(locs, ('aero', q, 'values'), file)}: aero.{q}.values: expected "
                                f"{' or '.join(kinds)} (found {ref.values})")
                continue
            for kind, key in (("percent_of_reference", "reference_m2"), ("delta_points", "reference_front_pct"),
                              ("coefficient", "reference_area_m2")):
                if ref.values == kind and getattr(ref, key) is None:
                    problems.append(f"{_where(locs, ('aero', q), file)}: aero.{q}.{key}: required when values "
                                    f"are {kind}")
        ax = setup.aero.axles
        if ax is not None and ax.values == "coefficient" and ax.reference_area_m2 is None:
            problems.append(f"{_where(locs, ('aero', 'axles'), file)}: aero.axles.reference_area_m2: required "
                            "when values are coefficient")
    if problems:
        raise InputError(f"{file}: {len(problems)} problem(s)", problems)


def _file_keys(node: Any, path: tuple = ()):
    """Each ``file:`` value under ``node`` (a setup's data) and its key path."""
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "file" and isinstance(v, str):
                yield path + (k,), v
            else:
                yield from _file_keys(v, path + (k,))
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            yield from _file_keys(v, path + (i,))


def setup_files(path: str | Path) -> list[str]:
    """The setup file and each file of its ``car:`` chain, in order (it loaded, so the chain is sound)."""
    out, here = [], Path(path)
    while here is not None and len(out) < MAX_CHAIN:
        out.append(os.path.normpath(str(here)))
        data, _ = load_yaml(here)
        ref = data.get("car") if isinstance(data, dict) else None
        here = here.parent / ref if isinstance(ref, str) else None
    return out


def input_paths(setup: Setup) -> list[str]:
    """Every file a setup names (``file:`` keys: maps, run lists, ``.aer``, track, log, road)."""
    return [v for _, v in _file_keys(setup.model_dump())]


def _check_files(data: Any, locs: Locations, file: str) -> list[str]:
    """Each ``file:`` a setup names is a regular file of bounded size (a FIFO or a device is named
    with its key before anything is read from it)."""
    from ridecalc.input import safefile

    problems = []
    for key, v in _file_keys(data):
        why = safefile.problem(v)
        if why is not None:
            problems.append(f"{_where(locs, key, file)}: {'.'.join(map(str, key))}: {v} {why}")
    return problems


def speed_range(start: float, stop: float, step: float) -> list[float]:
    """start, start + step, ... up to stop, with stop itself added when the steps miss it."""
    n = int((stop - start) / step + 1e-9) + 1
    out = [float(start + step * i) for i in range(n)]
    if stop - out[-1] > 1e-9:
        out.append(float(stop))
    return out


def speeds_of(setup: Setup) -> list[float]:
    """The setup's speed list for solve/stability: [start, stop, step] or 0..top speed by 10."""
    if setup.speeds_kph is None:
        return speed_range(0.0, setup.top_speed_kph, 10.0)
    return speed_range(*setup.speeds_kph)
