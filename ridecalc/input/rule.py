"""The rule a setup is judged by: one validated value, its bounds and defaults written once.

Every command that decides, gates or writes a setup (sweep, optimise, target, calibrate, compare,
report) judges it under a :class:`Rule`, passed by name. A field left ``None`` takes the setup's
own value when the rule is resolved for a setup (:meth:`Rule.of`): the top speed is the setup's
``top_speed_kph``; the reference speeds, the balance tolerance, the onset margin, the height
tolerance and the clearance come from its ``sweep:`` section (whose defaults and bounds are
these); the decision speed is the last reference speed.

    rule = Rule(margin_kph=15, rh_tolerance_mm=0.5)       # the rest from the setup
    rule.of(setup).clear_kph                               # top speed + margin [kph]
"""

from __future__ import annotations

import threading
from typing import Annotated, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ridecalc.errors import InputError
from ridecalc.input.config import (
    BalanceTolerancePct,
    ClearanceMm,
    MarginKph,
    MaxRisk,
    PosKph,
    RhToleranceMm,
    whole,
    num,
)

# the command line's name of each field, for its messages (the API speaks of the fields)
FLAGS = {"top_speed_kph": "--top-speed", "margin_kph": "--margin-kph", "rh_tolerance_mm": "--rh-tolerance-mm",
         "balance_tolerance_pct": "--balance-tolerance", "min_clearance_mm": "--min-clearance-mm",
         "decision_kph": "--at", "ref_speeds_kph": "--ref-speeds", "objective": "--objective",
         "road_seed": "--road-seed", "seeds": "--seeds", "roughness": "--roughness", "max_risk": "--max-risk"}
MAX_SEED = 2**32 - 1
_BUILDING = threading.local()  # Rule.build validating: its messages name the fields as the caller does


class Rule(BaseModel):
    """What a setup must hold to be picked or written (SPEC §13): its onset, by the linear analysis
    and (``time_domain``) the time domain, at least ``margin_kph`` over ``top_speed_kph``; its
    front balance within ``balance_tolerance_pct`` %-points of the base's at every reference speed;
    its floor above ``min_clearance_mm``; all still so with both static heights ``rh_tolerance_mm``
    either way, in every scenario of the setup (``scenarios``) and on every road of its seed
    ensemble (``road_seed``, ``seeds``, ``roughness`` replace the setup's road); with ``max_risk``
    and an ``uncertainty:`` section, its probability of an onset below top speed + margin at most
    that (:mod:`ridecalc.analysis.risk`). ``objective``
    and ``decision_kph`` say what "best" is among the setups that hold."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    top_speed_kph: PosKph | None = None
    margin_kph: MarginKph | None = None
    rh_tolerance_mm: RhToleranceMm | None = None
    balance_tolerance_pct: BalanceTolerancePct | None = None
    min_clearance_mm: ClearanceMm | None = None
    decision_kph: PosKph | None = None
    ref_speeds_kph: Annotated[tuple[PosKph, ...], Field(min_length=1, max_length=100)] | None = None
    objective: Literal["downforce", "laptime"] = "downforce"
    time_domain: Annotated[bool, Field(strict=True)] = True
    scenarios: Annotated[bool, Field(strict=True)] = True
    road_seed: whole(ge=0, le=MAX_SEED) | None = None
    seeds: whole(ge=1, le=100) | None = None
    roughness: num(ge=0, le=1000) | None = None
    max_risk: MaxRisk | None = None  # P(onset < top + margin) over the setup's uncertainty: at most this

    def __init__(self, **given):
        """``Rule(margin_kph=15, ...)``: a bad value is an InputError naming the field (as ``build``)."""
        if getattr(_BUILDING, "on", False):  # build's own validation says it in the caller's names
            super().__init__(**given)
            return
        try:
            super().__init__(**given)
        except ValidationError as exc:
            e = exc.errors()[0]
            key = str(e["loc"][0]) if e["loc"] else "rule"
            raise InputError(f"rule {key} {_shown(given.get(key))}: {_expected(e, _bounds(type(self), key))}") from None

    @classmethod
    def build(cls, rule: "Rule | None" = None, *, flags: bool | dict = False, **given) -> "Rule":
        """A rule from keyword arguments (``None``: not given), on top of ``rule`` when one is given;
        a bad value is an InputError naming it (as the command line's option with ``flags``: True
        for :data:`FLAGS`, or a mapping of the command's own names over them)."""
        given = {k: v for k, v in given.items() if v is not None}
        if "ref_speeds_kph" in given and not isinstance(given["ref_speeds_kph"], str):
            try:
                given["ref_speeds_kph"] = tuple(given["ref_speeds_kph"])
            except TypeError:
                pass
        for k in ("top_speed_kph", "margin_kph", "rh_tolerance_mm", "balance_tolerance_pct", "min_clearance_mm",
                  "decision_kph", "roughness", "max_risk"):  # numpy's and Python's whole numbers are numbers here
            v = given.get(k)
            if v is not None and not isinstance(v, bool) and hasattr(v, "__float__") and not isinstance(v, str):
                given[k] = float(v)
        if "ref_speeds_kph" in given and isinstance(given["ref_speeds_kph"], tuple):
            given["ref_speeds_kph"] = tuple(float(v) if not isinstance(v, bool) and hasattr(v, "__float__") else v
                                            for v in given["ref_speeds_kph"])
        for k in ("road_seed", "seeds"):
            v = given.get(k)
            if v is not None and not isinstance(v, bool) and hasattr(v, "__index__"):
                given[k] = int(v)
        base = rule.model_dump(exclude_unset=True) if rule is not None else {}
        unknown = sorted(set(given) - set(cls.model_fields))
        if unknown:
            raise InputError(f"rule: no field {unknown[0]!r} (fields: {', '.join(cls.model_fields)})")
        _BUILDING.on = True
        try:
            return cls.model_validate(base | given)
        except ValidationError as exc:
            e = exc.errors()[0]
            key = str(e["loc"][0]) if e["loc"] else "rule"
            names = FLAGS | (flags if isinstance(flags, dict) else {})
            name = names.get(key, key) if flags else f"rule {key}"
            value = (base | given).get(key)
            raise InputError(f"{name} {_shown(value)}: {_expected(e, _bounds(cls, key))}") from None
        finally:
            _BUILDING.on = False

    def of(self, setup) -> "Rule":
        """This rule with every field it leaves open taken from ``setup`` (its top speed and its
        ``sweep:`` section); checked as a whole (a decision speed needs a speed to decide at)."""
        cfg = setup.sweep
        out = self.model_copy(update={
            "top_speed_kph": setup.top_speed_kph if self.top_speed_kph is None else self.top_speed_kph,
            "margin_kph": cfg.margin_kph if self.margin_kph is None else self.margin_kph,
            "rh_tolerance_mm": cfg.rh_tolerance_mm if self.rh_tolerance_mm is None else self.rh_tolerance_mm,
            "balance_tolerance_pct": (cfg.balance_tolerance_pct if self.balance_tolerance_pct is None
                                      else self.balance_tolerance_pct),
            "min_clearance_mm": cfg.min_clearance_mm if self.min_clearance_mm is None else self.min_clearance_mm,
            "max_risk": cfg.max_risk if self.max_risk is None else self.max_risk,
            "ref_speeds_kph": (tuple(float(v) for v in cfg.reference_speeds_kph) if self.ref_speeds_kph is None
                               else self.ref_speeds_kph)})
        if out.decision_kph is None:
            out = out.model_copy(update={"decision_kph": float(out.ref_speeds_kph[-1])})
        return out

    # what the analyses read ------------------------------------------------------------------
    @property
    def resolved(self) -> bool:
        return None not in (self.top_speed_kph, self.margin_kph, self.rh_tolerance_mm, self.balance_tolerance_pct,
                            self.min_clearance_mm, self.decision_kph, self.ref_speeds_kph)

    @property
    def clear_kph(self) -> float:
        """The speed an onset must not come before: the top speed plus the margin [kph]."""
        return float(self.top_speed_kph + self.margin_kph)

    @property
    def speeds_kph(self) -> list[float]:
        """The quasi-static speeds the rule judges at: the reference speeds, the top speed and the
        decision speed, sorted, each once [kph]."""
        return sorted(set(float(v) for v in (*self.ref_speeds_kph, self.top_speed_kph, self.decision_kph)))

    @property
    def decision_index(self) -> int:
        return self.speeds_kph.index(float(self.decision_kph))

    def describe(self) -> dict:
        """The rule's figures by name (what JSON outputs carry)."""
        return self.model_dump() | {"clear_kph": self.clear_kph if self.resolved else None}


def _shown(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, tuple):
        return ",".join(_shown(x) for x in v)
    return repr(v) if isinstance(v, str) else str(v)


def _number(x) -> str:
    """A bound as written: a whole number whole (4294967295, not 4.29497e+09)."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else f"{x:g}"


def _bounds(cls, key: str) -> dict:
    """The bounds declared on a field ({"gt"|"ge": lo, "lt"|"le": hi}), read from its annotation."""
    out: dict = {}
    field = cls.model_fields.get(key)

    def walk(ann):
        for m in getattr(ann, "__metadata__", ()):
            for c in getattr(m, "metadata", ()):
                for name in ("gt", "ge", "lt", "le"):
                    if getattr(c, name, None) is not None:
                        out[name] = getattr(c, name)
        for a in get_args(ann):
            walk(a)

    if field is not None:
        walk(field.annotation)
    return out


def _expected(e: dict, bounds: dict) -> str:
    ctx = bounds if e.get("ctx") and set(e["ctx"]) & {"gt", "ge", "lt", "le"} else {}
    lo = ctx.get("gt", ctx.get("ge"))
    hi = ctx.get("lt", ctx.get("le"))
    if lo is not None or hi is not None:
        bits = []
        if lo is not None:
            bits.append(f"{'>' if 'gt' in ctx else '>='} {_number(lo)}")
        if hi is not None:
            bits.append(f"{'<' if 'lt' in ctx else '<='} {_number(hi)}")
        return "expected a number " + " and ".join(bits)
    return e["msg"][0].lower() + e["msg"][1:]
