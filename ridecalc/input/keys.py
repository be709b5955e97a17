"""A setup's keys by their dotted names, as the YAML writes them: ``suspension.rear.spring_n_per_mm``,
``static_ride_height_mm.front``, ``aero.wings.0.angle_deg`` (a list's item by its index).

The one place that reads and writes a key of a setup's data (``model_dump()``) and says what a
scenario changes. Changing keys and validating the result as a file would be is
:func:`ridecalc.analysis.setups.with_values` (the element laws' checks live above this layer).
"""

from __future__ import annotations

import math

from ridecalc.errors import InputError

MISSING = KeyError  # what :func:`get` gives for a key that is not there
DELTA_KEYS = ("static_ride_height_mm",)  # keys (and keys below them) whose scenario value is a change


def get(data, key: str):
    """The value at the dotted ``key`` of a setup's data, or :data:`MISSING`."""
    node = data
    for part in key.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return MISSING
    return node


def put(data, key: str, value) -> None:
    """Set the dotted ``key`` of a setup's data (which has it) to ``value``; a whole-number key keeps
    a whole number (500.0 is written 500)."""
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node[part]
    last = parts[-1]
    old = node[int(last)] if isinstance(node, list) else node.get(last)
    if isinstance(old, int) and not isinstance(old, bool) and isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def number_at(data: dict, key: str, where: str, hint: str = "") -> float:
    """The number at the dotted ``key`` of a setup's data, or an InputError starting with ``where``:
    no such key (the keys there listed, else ``hint``), or not a number."""
    v = get(data, key)
    if v is MISSING:
        parent = key.rpartition(".")[0]
        node = get(data, parent) if parent else data
        near = sorted(node)[:12] if isinstance(node, dict) else []
        there = f" (keys there: {', '.join(near)})" if near else hint
        raise InputError(f"{where}: no such key in the setup or its car{there}")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}: not a number in the setup (it is {v!r})")
    return v


def is_change(key: str) -> bool:
    """A scenario's value for ``key`` is a change, not a value (the static heights: wear)."""
    return any(key == k or key.startswith(k + ".") for k in DELTA_KEYS)


def _flat(spec: dict, prefix: str = ""):
    for k, v in spec.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and "delta" not in v:
            yield from _flat(v, key + ".")
        else:
            yield key, v


def scenario_changes(setup, name: str) -> list[tuple[str, float]]:
    """The scenario ``name`` of ``setup`` as (dotted key, new value), checked against the setup; an
    error names ``scenarios.NAME.KEY`` and what is wrong. A value replaces the setup's, except
    that the static ride heights are changes and any key may be given as ``{delta: X}``."""
    if name not in setup.scenarios:
        known = ", ".join(setup.scenarios) or "none"
        raise InputError(f"no scenario {name!r} (the setup's scenarios: {known})")
    data = setup.model_dump()
    out = []
    for key, v in _flat(setup.scenarios[name]):
        where = f"scenarios.{name}.{key}"
        if isinstance(v, dict) and set(v) != {"delta"}:
            raise InputError(f"{where}: a change is written {{delta: X}} alone (found the keys {', '.join(map(str, v))})")
        old = number_at(data, key, where)
        amount = v["delta"] if isinstance(v, dict) else v
        if isinstance(amount, bool) or not isinstance(amount, (int, float)) or not math.isfinite(amount):
            raise InputError(f"{where}: expected a finite number (found {amount!r})")
        delta = isinstance(v, dict) or is_change(key)
        out.append((key, float(old) + float(amount) if delta else float(amount)))
    return out
