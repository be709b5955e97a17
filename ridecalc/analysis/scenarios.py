"""Scenarios: named sets of key overrides a setup carries (``scenarios:``), such as the fuel load
at the start and the end of a stint or a worn plank, in which the sweep's pick must still qualify
and in which any command can run (``--scenario NAME``).

A scenario's keys are dotted (``mass.total_kg: 790``) or nested (``static_ride_height_mm: {front:
-1.5}``). A value replaces the setup's, except that the static ride heights are changes (plank or
tyre wear lowers the car by so much) and any key may be given as a change with ``{delta: X}``.
"""

from __future__ import annotations

from ridecalc.analysis import study
from ridecalc.errors import InputError

DELTA_KEYS = ("static_ride_height_mm",)  # keys (and keys below them) whose scenario value is a change


def _is_delta_key(key: str) -> bool:
    return any(key == k or key.startswith(k + ".") for k in DELTA_KEYS)


def _flat(spec: dict, prefix: str = ""):
    for k, v in spec.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and "delta" not in v:
            yield from _flat(v, key + ".")
        else:
            yield key, v


def changes(setup, name: str) -> list[tuple[str, float]]:
    """The scenario ``name`` of ``setup`` as (dotted key, new value), checked against the setup;
    an error names ``scenarios.NAME.KEY`` and what is wrong."""
    import math

    if name not in setup.scenarios:
        known = ", ".join(setup.scenarios) or "none"
        raise InputError(f"{setup.name}: no scenario {name!r} (the setup's scenarios: {known})")
    data = setup.model_dump()
    out = []
    for key, v in _flat(setup.scenarios[name]):
        where = f"scenarios.{name}.{key}"
        if isinstance(v, dict) and set(v) != {"delta"}:
            raise InputError(f"{where}: a change is written {{delta: X}} alone (found the keys {', '.join(map(str, v))})")
        old = study.number_at(data, key, where)
        amount = v["delta"] if isinstance(v, dict) else v
        if isinstance(amount, bool) or not isinstance(amount, (int, float)) or not math.isfinite(amount):
            raise InputError(f"{where}: expected a finite number (found {amount!r})")
        delta = isinstance(v, dict) or _is_delta_key(key)
        out.append((key, float(old) + float(amount) if delta else float(amount)))
    return out


def apply(setup, name: str):
    """``setup`` in scenario ``name``, validated like a file (its own scenarios kept). Where the
    static heights change (wear) and the decay functions are referenced to the static heights,
    the reference stays at the setup's own: the floor's aero does not wear with the plank."""
    from pydantic import ValidationError

    from ridecalc.physics.car import static_problems

    label = f"{setup.name} [{name}]"
    data = setup.model_dump()
    moved = False
    try:
        found = changes(setup, name)
    except InputError as exc:
        raise InputError(f"{setup.name}: {exc}") from None
    for key, value in found:
        old = study._get(data, key)
        study._set(data, key, int(value) if isinstance(old, int) and float(value).is_integer() else value)
        moved |= _is_delta_key(key)
    decay = (data.get("aero") or {}).get("decay")
    if moved and isinstance(decay, dict) and decay.get("reference") == "static":
        sr = setup.static_ride_height_mm
        decay["reference"] = {"front_mm": sr.front, "rear_mm": sr.rear}
    data["name"] = label
    try:
        out = type(setup).model_validate(data)
    except ValidationError as exc:
        e = exc.errors()[0]
        raise InputError(f"{setup.name}: scenario {name}: {'.'.join(str(x) for x in e['loc'])}: {e['msg']}") from None
    problems = static_problems(out)
    if problems:
        key, msg = problems[0]
        raise InputError(f"{setup.name}: scenario {name}: {'.'.join(key)}: {msg}")
    return out


def all_of(setup) -> list:
    """The setup in each of its scenarios, in their order."""
    return [apply(setup, n) for n in setup.scenarios]
