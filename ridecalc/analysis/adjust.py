"""Values a crew can set: a written setup's keys rounded to the car's adjuster steps.

A solver or an optimiser answers 17.16398625 mm; the crew sets 17.2. Every setup a command writes
(``target -o``, ``optimise -o``, ``calibrate -o``) has the keys it changes rounded to the step of
the car's ``adjusters.steps`` for that key, or else to the default step of the key's kind (its
unit suffix, :data:`DEFAULT_STEPS`), and is judged as rounded. Keys of the model rather than the
car (the maps' correlation, the decay, the aero lag, the logger's offsets) are not set by a crew
and are written as fitted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ridecalc.analysis.setups import with_values
from ridecalc.input import keys

# the default step of a key by its unit (longest suffix first): what a crew can set and measure
DEFAULT_STEPS = (("_n_s_per_mm", 0.1), ("_n_per_mm", 1.0), ("_n_per_deg", 1.0), ("_mm", 0.1), ("_deg", 0.1),
                 ("_kg", 0.1), ("_pct", 0.1), ("_hz", 0.01), ("_kpa", 1.0), ("_m", 0.001))
MODEL_KEYS = ("aero.correlation.", "aero.decay.", "aero.unsteady.", "log.", "manoeuvre.")  # not a crew's


@dataclass(frozen=True)
class Rounded:
    key: str
    value: float      # as solved
    set_to: float     # as the crew sets it
    step: float       # NaN: not rounded (a model key, or no step for its kind)


def step_of(setup, key: str) -> float:
    """The step ``key`` is set in (NaN: none, the value is written as it is)."""
    adj = getattr(setup, "adjusters", None)
    if adj is not None and key in adj.steps:
        return float(adj.steps[key])
    if key.startswith(MODEL_KEYS):
        return math.nan
    for part in reversed(key.split(".")):  # the unit is the innermost named one: static_ride_height_mm.front
        step = next((step for suffix, step in DEFAULT_STEPS if part.endswith(suffix)), None)
        if step is not None:
            return step
    return math.nan


def to_step(value, step: float):
    """``value`` (a number or an array) on the nearest multiple of ``step``, as the shortest decimal
    that is (17.2, not 17.200000000000003)."""
    if not math.isfinite(step):
        return value if isinstance(value, np.ndarray) else float(value)
    digits = max(0, -math.floor(math.log10(step)) + 2)
    out = np.round(np.round(np.asarray(value, float) / step) * step, digits)
    return out if isinstance(value, np.ndarray) else float(out)


def rounded(setup, names: list[str], name: str | None = None, said: str = "rounded to the crew's steps:"):
    """The setup with the keys ``names`` rounded to their steps, validated as a file would be, and each key's
    rounding (:class:`Rounded`)."""
    data = setup.model_dump()
    out = []
    for k in names:
        v = float(keys.number_at(data, k, f"{said} {k}"))
        step = step_of(setup, k)
        out.append(Rounded(k, v, to_step(v, step), step))
    if not out:
        return setup, out
    new = with_values(setup, {r.key: r.set_to for r in out}, name or setup.name, said=said)
    return new, out
