"""One verdict: whether a setup holds the rule, asked the same way by every command.

:func:`judge` runs a setup (or several) through the sweep's whole check under a
:class:`ridecalc.input.rule.Rule` (:func:`ride_height_sweep.evaluate`): the quasi-static
solve at the rule's speeds (balance against the base's, the floor's clearance), the linear onset
and, with the time domain, the setup's run on its road; then the +-tolerance neighbours, the
scenarios and every road of the seed ensemble. sweep and optimise pick among the points that
pass this check; target, calibrate and optimise say it of the setup they write, compare of each
setup it compares, report of the setup it describes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ridecalc.analysis import ride_height_sweep as sweepmod
from ridecalc.input.rule import Rule

__all__ = ["Verdict", "judge", "ready", "of_point"]


@dataclass(frozen=True)
class Verdict:
    """Whether one setup holds ``rule`` and, if not, why (``code`` as the sweep's ``ruled_out``)."""

    setup: str                # its name
    holds: bool
    code: str                 # "" when it holds; onset, margin, coverage, clearance, balance, tolerance, seeds, ...
    why: str                  # in words ("holds" when it does)
    onset_kph: float          # its own onset, the earlier of the analyses (NaN: none up to reach_kph)
    onset_source: str         # linear, divergence, time domain ("" without one)
    reach_kph: float          # the highest speed both analyses looked at
    rule: Rule

    def line(self) -> str:
        """The verdict in one line, as a command prints it first."""
        onset = (f"onset {self.onset_kph:.1f} kph ({self.onset_source})" if np.isfinite(self.onset_kph)
                 else f"no onset up to {self.reach_kph:.0f} kph")
        what = "linear and time domain" if self.rule.time_domain else "linear only"
        if self.holds:
            also = [f"+-{self.rule.rh_tolerance_mm:g} mm"] if self.rule.rh_tolerance_mm > 0 else []
            also += ["its scenarios"] if self.rule.scenarios else []
            also += ["its roads"] if self.rule.time_domain else []
            return (f"holds the rule ({what}, {self.rule.clear_kph:g} kph needed): {onset}"
                    + (f"; with {', '.join(also)}" if also else ""))
        return f"fails the rule ({what}, {self.rule.clear_kph:g} kph needed): {self.why}"

    def to_dict(self) -> dict:
        return {"holds": self.holds, "code": self.code, "why": self.why,
                "onset_kph": float(self.onset_kph) if np.isfinite(self.onset_kph) else None,
                "onset_source": self.onset_source, "reach_kph": float(self.reach_kph),
                "clear_kph": self.rule.clear_kph, "time_domain": self.rule.time_domain}


def ready(setup, rule: Rule):
    """The setup as the rule runs it: its road replaced where the rule says (``road_seed``,
    ``seeds``, ``roughness``), its default ramp (no manoeuvre of its own) reaching the rule's top
    speed plus margin."""
    from ridecalc.analysis import setups
    from ridecalc.input.config import MAX_KPH, default_manoeuvre

    setup = setups.with_road(setup, rule.road_seed, rule.roughness, rule.seeds)
    clear = (rule if rule.resolved else rule.of(setup)).clear_kph
    if "manoeuvre" not in setup.model_fields_set and setup.manoeuvre.to_kph < clear:
        setup = setup.model_copy(update={"manoeuvre": default_manoeuvre(min(clear, MAX_KPH))})
    return setup


def judge(setups, rule: Rule | None = None, base=None, progress=None) -> list[Verdict]:
    """The verdict of each setup under ``rule`` (default: the setup's own, from its ``sweep:``
    section). Balance is judged against ``base``'s (default: each setup against itself, so that
    a setup written to move the balance is judged on how its balance holds, not that it moved)."""
    one = not isinstance(setups, (list, tuple))
    group = [setups] if one else list(setups)
    rule = rule or Rule()
    out = []
    if base is None:
        for s in group:
            out += _verdicts(s, [s], rule, progress)
    else:
        out = _verdicts(base, group, rule, progress)
    return out[0] if one else out


def _verdicts(base, setups: list, rule: Rule, progress) -> list[Verdict]:
    from ridecalc.analysis import runs

    base = ready(base, rule)
    r = rule if rule.resolved else rule.of(base)
    setups = [ready(s, r) for s in setups]
    if runs.is_quarter(base):  # one static height each: the quarter car's own check
        out = []
        for s in setups:
            q = sweepmod.quarter_run(s, [s.static_ride_height_mm], r, progress=progress)
            i = q.base_index
            why = next((w for c, ok, w in q.checked if c == i and not ok), "") or q.ruled_out[i]
            out.append(Verdict(s.name, q.best == i, q.ruled_out[i] if q.best != i else "",
                               "holds" if q.best == i else why or "ruled out", float(q.onset_kph[i]),
                               "", float(min(q.stab_max_kph, q.td_max_kph)), r))
        return out
    res = sweepmod.evaluate(base, setups, 0, r, progress=progress, candidates=-1)
    return [of_point(res, i, s.name) for i, s in enumerate(setups)]


def of_point(res, i: int, name: str = "") -> Verdict:
    """The verdict the sweep's evaluation gave point ``i`` (a point holds when its candidate
    checks passed: every point of :func:`judge`, the pick of a sweep or an optimisation)."""
    code, why = res.ruled_out[i], res.ruled_out_detail[i]
    holds = code == "" and any(c == i and passed for c, passed, _ in res.checked)
    if not holds and not code:
        code, why = "unchecked", why or "not checked"
    return Verdict(name or f"point {i}", holds, code, "holds" if holds else why, float(res.onset_kph[i]),
                   res.onset_source[i], float(res.reach_kph), res.rule)
