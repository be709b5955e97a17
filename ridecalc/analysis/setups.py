"""A setup as a file would be: loaded, changed or put in a scenario, and validated the same way.

One path for every setup ridecalc makes: the file's schema and its checks across keys
(:mod:`ridecalc.input.config`), then what the element laws say is impossible before any solve
(:func:`ridecalc.physics.car.static_problems`: a corner that cannot carry its load, a tyre with no
stiffness, a mass damper heavier than the body). :func:`load_setup` reads a file that way;
:func:`with_values` changes dotted keys (``ridecalc.set_values``, a study's points, the
optimiser's, a target's, a calibration's); :func:`in_scenario` applies a scenario.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from ridecalc.errors import InputError
from ridecalc.input import config, keys, uncertainty
from ridecalc.physics.car import static_problems


def load_setup(path: str | Path):
    """Read a setup (and the car it names), merge, validate; every problem named with its file,
    line and key (an InputError listing them)."""
    loaded = config.load_document(path)
    s, locs, file = loaded.setup, loaded.locations, loaded.file
    problems = [f"{config.where(locs, key, file)}: {'.'.join(key)}: {msg}" for key, msg in static_problems(s)]
    problems += loaded.scenario_problems
    problems += [f"{config.where(locs, loc, file)}: {msg}" for loc, msg in uncertainty.problems(s)]
    problems += _adjuster_problems(s, locs, file)
    if not problems:  # each scenario's car, as the element laws see it (a negative inerter, a soft tyre)
        for name in s.scenarios:
            try:
                in_scenario(s, name)
            except InputError as exc:
                problems.append(f"{config.where(locs, ('scenarios', name), file)}: {str(exc).removeprefix(s.name + ': ')}")
    if problems:
        raise InputError(f"{file}: {len(problems)} problem(s)", problems)
    return s


def _adjuster_problems(s, locs, file: str) -> list[str]:
    """Each key of ``adjusters.steps`` is a numeric key of the setup (a misspelt one would round nothing)."""
    adj = getattr(s, "adjusters", None)
    if adj is None or not adj.steps:
        return []
    data, out = s.model_dump(), []
    for key in adj.steps:
        try:
            keys.number_at(data, key, f"adjusters.steps.{key}")
        except InputError as exc:
            out.append(f"{config.where(locs, ('adjusters', 'steps', key), file)}: {exc}")
    return out


def with_values(base, values: dict, name: str | None = None, *, said: str = "--vary at", checked: bool = False):
    """``base`` with the dotted keys of ``values`` set, validated as a file would be; an error starts
    with ``said`` and the values. ``checked``: the checks across keys and the element laws' were
    made for these values already (a study's points, when the study began)."""
    data = base.model_dump()
    for k, v in values.items():
        keys.put(data, k, float(v))  # a whole-number key stays whole (keys.put)
    data["name"] = base.name if name is None else name
    where = ", ".join(f"{k}={float(v):g}" for k, v in values.items())
    return validated(base, data, f"{said} {where}", checked=checked)


def validated(base, data: dict, said: str, *, checked: bool = False):
    """``data`` (a setup's ``model_dump()``, changed) as a setup of ``base``'s kind, with the file's
    checks; an error says ``said: key: what``."""
    try:
        s = type(base).model_validate(data)
    except ValidationError as exc:
        e = exc.errors()[0]
        raise InputError(f"{said}: {'.'.join(str(x) for x in e['loc'])}: {e['msg']}") from None
    if checked:
        return s
    try:
        config.check_physical(s)
    except InputError as exc:
        first = (getattr(exc, "problems", None) or [str(exc)])[0]
        raise InputError(f"{said}: {first.split(': ', 1)[-1]}") from None
    problems = static_problems(s)  # a quarter car's too (its corner, a mass damper)
    if problems:
        key, msg = problems[0]
        raise InputError(f"{said}: {'.'.join(key)}: {msg}")
    return s


def with_road(setup, seed: int | None = None, scale: float | None = None, seeds: int | None = None):
    """The setup with its road roughness seed, scale or ensemble size replaced (None keeps it)."""
    if seed is None and scale is None and seeds is None:
        return setup
    rough = setup.road.roughness or config.Roughness(scale=0.0)
    update = {k: v for k, v in (("seed", seed), ("scale", scale), ("seeds", seeds)) if v is not None}
    road = setup.road.model_copy(update={"roughness": rough.model_copy(update=update)})
    return setup.model_copy(update={"road": road})


def in_scenario(setup, name: str):
    """``setup`` in its scenario ``name``, validated like a file (its own scenarios kept). Where the
    static heights change (wear) and the decay functions are referenced to the static heights,
    the reference stays at the setup's own: the floor's aero does not wear with the plank."""
    try:
        found = keys.scenario_changes(setup, name)
    except InputError as exc:
        raise InputError(f"{setup.name}: {exc}") from None
    data = setup.model_dump()
    moved = False
    for key, value in found:
        keys.put(data, key, value)  # a whole-number key stays whole (keys.put)
        moved |= keys.is_change(key)
    decay = (data.get("aero") or {}).get("decay")
    if moved and isinstance(decay, dict) and decay.get("reference") == "static":
        sr = setup.static_ride_height_mm
        decay["reference"] = {"front_mm": sr.front, "rear_mm": sr.rear}
    data["name"] = f"{setup.name} [{name}]"
    return _scenario_checked(setup, data, name)


def _scenario_checked(setup, data: dict, name: str):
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
