"""A setup's ``uncertainty:`` section resolved against its values: which keys, which distribution,
how wide, in the keys' own units.

The schema (:class:`ridecalc.input.config.Uncertainty`) checks each entry on its own; what needs the
setup's values is here, once, for :func:`ridecalc.analysis.setups.load_setup` and the risk analysis
alike: a key must be a number of the setup, a spread in % of its value must not be 0 wide.
"""

from __future__ import annotations

from dataclasses import dataclass

from ridecalc.errors import InputError
from ridecalc.input import keys


@dataclass(frozen=True)
class Input:
    """One uncertain key: its nominal ``value``, its distribution ``kind`` (``normal`` or
    ``uniform``) and ``scale`` (the standard deviation, or the half-width of the uniform), in the
    key's unit; ``group``: the index of its correlated group (None: independent)."""

    key: str
    value: float
    kind: str
    scale: float
    group: int | None = None

    def describe(self) -> str:
        if self.kind == "uniform":
            return f"uniform {self.value:g} +- {self.scale:g}"
        return f"normal {self.value:g}, sd {self.scale:g}"


def inputs(setup) -> tuple[list[Input], list]:
    """The setup's uncertain keys, in the file's order (the single ones, then each group's), and
    the groups' covariance matrices (lists of rows); an InputError naming ``uncertainty.KEY`` for
    the first key that is not a number of the setup, or has no spread."""
    u = setup.uncertainty
    if u is None:
        raise InputError(f"{setup.name}: no uncertainty: section (add one to the setup or its car: "
                         "uncertainty: {static_ride_height_mm.front: {tolerance: 0.5}})")
    data = setup.model_dump()
    out: list[Input] = []
    for key, sp in u.spreads.items():
        v = float(keys.number_at(data, key, f"uncertainty.{key}"))
        if sp.tolerance is not None:
            out.append(Input(key, v, "uniform", float(sp.tolerance)))
            continue
        scale = float(sp.sd) if sp.sd is not None else abs(v) * float(sp.sd_pct) / 100.0
        if not scale > 0:
            raise InputError(f"uncertainty.{key}: sd_pct {sp.sd_pct:g} % of {v:g} is no spread; give sd in the key's unit")
        out.append(Input(key, v, "normal", scale))
    for g, group in enumerate(u.groups):
        for i, key in enumerate(group.keys):
            v = float(keys.number_at(data, key, f"uncertainty.groups.{g}.keys.{i} ({key})"))
            out.append(Input(key, v, "normal", float(group.covariance[i][i]) ** 0.5, g))
    return out, [g.covariance for g in u.groups]


def problems(setup) -> list[tuple[tuple, str]]:
    """What :func:`inputs` refuses, as (the key's place in the file, the message naming the key);
    none without an ``uncertainty:`` section."""
    if setup.uncertainty is None:
        return []
    try:
        inputs(setup)
    except InputError as exc:
        head = str(exc).split(":", 1)[0].split(" ", 1)[0].split(".")
        loc = ("uncertainty", "groups") if head[1:2] == ["groups"] else ("uncertainty", ".".join(head[1:]))
        return [(loc, str(exc))]
    return []
