"""Side-by-side figures of two setups, and the ``--fail-if`` conditions scripts check them with.

Each figure has a name with its unit (``downforce_250kph_n``, ``stability_onset_kph``); a condition
is ``WHICH.NAME OP NUMBER`` with WHICH one of ``a``, ``b``, ``delta`` (b - a) and OP one of
``< <= > >= == !=``, e.g. ``delta.downforce_250kph_n < -100``, ``b.td_onset_kph < 260`` or
``delta.lap_time_s > 0.2`` (half cars whose car or setup names a ``lap.track``).
A missing onset is +infinity ("no porpoising" is the highest); the delta of two missing onsets is
0, of a missing and a found one +-infinity, so ``delta.stability_onset_kph < 0`` holds exactly
when b porpoises earlier than a (or at all, where a does not).

Each setup is analysed over its rule's range, to its top speed plus the margin (the linear
analysis on the stability command's speed step, so the two agree), and judged by the rule
(:func:`ridecalc.analysis.verdict.judge`): ``holds_rule`` is 1 or 0. An onset compared with a
speed beyond what was analysed (``b.stability_onset_kph < 400`` where no onset was found up to
300) cannot be answered: an error that says so.
"""

from __future__ import annotations

import math
import operator
import os
import re
from dataclasses import dataclass, field

import numpy as np

from ridecalc.analysis import runs
from ridecalc.errors import InputError

OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq,
       "!=": operator.ne}
_NUMBER = r"[-+]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|inf)"
_COND = re.compile(rf"^\s*([a-z]|delta(?:_[b-z])?)\.([a-z0-9_]+)\s*(<=|>=|==|!=|<|>)\s*({_NUMBER})\s*$")


@dataclass
class Comparison:
    name_a: str
    name_b: str
    figures: list[tuple]                      # (name, a, b[, c, ...]): one value per setup
    reach_kph: dict = None                    # letter -> the highest speed each analysis looked at
    names: list[str] | None = None            # every setup's name, a first (default: a and b)
    differs: list = field(default_factory=list)   # (input key, its value in each setup) where they differ

    @property
    def letters(self) -> list[str]:
        return LETTERS[: len(self.names or [self.name_a, self.name_b])]

    def value(self, which: str, name: str) -> float:
        for n, *vals in self.figures:
            if n == name:
                if which == "delta":
                    return delta(vals[0], vals[1])
                if which.startswith("delta_"):
                    return delta(vals[0], vals[self.letters.index(which[6:])])
                return vals[self.letters.index(which)]
        raise InputError(f"--fail-if: no figure named '{name}' (there are: {', '.join(n for n, *_ in self.figures)})")


LETTERS = "abcdefghijklmnopqrstuvwxyz"
MAX_SETUPS = len(LETTERS)


def delta(a: float, b: float) -> float:
    """b - a, where two missing onsets (+inf each: no porpoising) differ by 0, not NaN."""
    return 0.0 if a == b else b - a


def _onset(x: float) -> float:
    return math.inf if x is None or not np.isfinite(x) else float(x)


def has_lap(setup) -> bool:
    """A half car with a track to lap (``lap.track``) gets a lap-time figure."""
    return not runs.is_quarter(setup) and setup.lap.track is not None


def figure_names(quarter: bool, speeds_kph: list[float], time_domain: bool, lap: bool = False) -> list[str]:
    """The names ``figures_of`` gives, known before any work (so a misspelt condition fails first)."""
    names = []
    for v in speeds_kph:
        tag = f"{v:g}kph"
        names += ([f"rh_{tag}_mm", f"downforce_{tag}_n"] if quarter else
                  [f"frh_{tag}_mm", f"rrh_{tag}_mm", f"downforce_{tag}_n", f"drag_{tag}_n", f"balance_{tag}_pct",
                   f"efficiency_{tag}"])
    names += ["stability_onset_kph", "stability_hz", "holds_rule"]
    if time_domain:
        names += ["td_onset_kph", "td_hz", "td_peak_g", "td_wk_rms_m_s2"]
    if lap:
        names += ["lap_time_s"]
    return names


def check_conditions(conditions: list[str], quarter: bool, speeds_kph: list[float], time_domain: bool,
                     lap: bool = False, setups: int = 2) -> None:
    """Every ``--fail-if`` names a setup and a figure this comparison will have."""
    names = figure_names(quarter, speeds_kph, time_domain, lap)
    letters = LETTERS[:setups]
    for text in conditions:
        which, name, _, _ = parse_condition(text)
        if which.removeprefix("delta_") not in letters and which != "delta":
            whiches = ", ".join([*letters, "delta"] + [f"delta_{x}" for x in letters[2:]])
            raise InputError(f"--fail-if {text!r}: expected WHICH.NAME OP NUMBER with WHICH one of {whiches} "
                             f"(this comparison has {setups} setups)")
        if name not in names:
            hint = " (time-domain figures need --time-domain)" if name.startswith("td_") and not time_domain else ""
            raise InputError(f"--fail-if {text!r}: no figure named '{name}'{hint}; there are: {', '.join(names)}")


def figures_of(setup, speeds_kph: list[float], time_domain: bool, lap: bool = False,
               rule=None) -> tuple[dict[str, float], dict]:
    """The figures of one setup: quasi-static at each speed, stability onset, time-domain onset
    (both analysed to the rule's top speed plus margin), whether it holds the rule, and with ``lap``
    its lap time (porpoising's cost included with the time domain); and the highest speed each
    analysis looked at."""
    from ridecalc.analysis import verdict
    from ridecalc.input.config import speed_range
    from ridecalc.input.rule import Rule

    rule = (rule or Rule()).model_copy(update={"time_domain": time_domain})
    setup = verdict.ready(setup, rule)
    clear = rule.of(setup).clear_kph
    step = float(setup.speeds_kph[2]) if setup.speeds_kph is not None else 10.0  # the stability command's
    out: dict[str, float] = {}
    st, res = runs.stability_of([setup], speed_range(0.0, max(clear, step), step))
    _, qs = runs.solve([setup], speeds_kph)
    quarter = runs.is_quarter(setup)
    for k, v in enumerate(speeds_kph):
        tag = f"{v:g}kph"
        if quarter:
            out[f"rh_{tag}_mm"] = qs["rh"][0, k] * 1e3
            out[f"downforce_{tag}_n"] = qs["aero"][0, k]
            continue
        fz = qs["aero_f"][0, k] + qs["aero_r"][0, k]
        out[f"frh_{tag}_mm"] = qs["frh"][0, k] * 1e3
        out[f"rrh_{tag}_mm"] = qs["rrh"][0, k] * 1e3
        out[f"downforce_{tag}_n"] = fz
        out[f"drag_{tag}_n"] = qs["drag"][0, k]
        out[f"balance_{tag}_pct"] = 100 * qs.balance_front[0, k]
        out[f"efficiency_{tag}"] = fz / qs["drag"][0, k] if qs["drag"][0, k] > 0 else math.nan
    out["stability_onset_kph"] = _onset(st.onset_kph[0])
    out["stability_hz"] = float(st.onset_hz[0])
    out["holds_rule"] = float(verdict.judge(setup, rule).holds)
    reach = {"linear stability": float(st.speed_kph[-1])}
    if time_domain:
        sim = runs.simulate([setup])
        v = sim.verdicts[0]
        reach["time domain"] = float(sim.sim.speed_kph.max())
        out["td_onset_kph"] = _onset(v.onset_kph if v.porpoising else None)
        out["td_hz"] = v.freq_hz
        out["td_peak_g"] = v.peak_g
        out["td_wk_rms_m_s2"] = v.wk_rms_m_s2
    if lap:
        from ridecalc.analysis import lap_time

        out["lap_time_s"] = lap_time.lap_of(setup, lap_time.track_of(setup), time_domain=time_domain).lap.lap_time_s
    return out, reach


def compare(a, b, speeds_kph: list[float], time_domain: bool, *more, rule=None) -> Comparison:
    """Every setup (``b`` and ``more``) against ``a``: its figures, and which inputs differ."""
    setups = [a, b, *more]
    if len(setups) > MAX_SETUPS:
        raise InputError(f"compare: at most {MAX_SETUPS} setups")
    if len({runs.is_quarter(s) for s in setups}) > 1:
        raise InputError("compare: the setups must all be half cars, or all quarter cars")
    lap = all(has_lap(s) for s in setups)
    got = [figures_of(s, speeds_kph, time_domain, lap, rule) for s in setups]
    letters = LETTERS[: len(setups)]
    figures = [(n, *(f[n] for f, _ in got)) for n in got[0][0]]
    return Comparison(a.name, b.name, figures, {x: r for x, (_, r) in zip(letters, got)},
                      [s.name for s in setups], differences(setups))


def differences(setups) -> list[tuple[str, list]]:
    """Each input key (after the car: chains are merged) whose value is not the same in every setup,
    with its value in each (None where a setup does not have it)."""
    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict) and v:
                yield from flat(v, f"{prefix}{k}.")
            else:
                yield f"{prefix}{k}", v

    def same(v, key=""):  # 4 and 4.0 are one value (a YAML list of ints against the car's floats)
        if isinstance(v, str) and key.endswith(".file"):  # one file however the setups' folders reach it
            return os.path.realpath(v)
        if isinstance(v, bool) or not isinstance(v, (int, float, list, tuple)):
            return repr(v)
        return repr([same(x) for x in v]) if isinstance(v, (list, tuple)) else repr(float(v))

    dumps = [dict(flat(s.model_dump(exclude_none=True))) for s in setups]
    keys = list(dict.fromkeys(k for d in dumps for k in d if k not in ("name", "car")))  # car: merged already
    return [(k, [d.get(k) for d in dumps]) for k in keys if len({same(d.get(k), k) for d in dumps}) > 1]


def parse_condition(text: str) -> tuple[str, str, str, float]:
    m = _COND.match(text)
    if not m:
        raise InputError(f"--fail-if {text!r}: expected WHICH.NAME OP NUMBER, e.g. 'delta.downforce_250kph_n < -100' "
                         "(WHICH: a setup's letter a, b, c, ..., delta = b - a or delta_c = c - a, ...; "
                         "OP: < <= > >= == !=)")
    return m.group(1), m.group(2), m.group(3), float(m.group(4))


def failing(cmp: Comparison, conditions: list[str]) -> list[str]:
    """The conditions that hold (each one a reason to fail)."""
    held = []
    for text in conditions:
        which, name, op, number = parse_condition(text)
        value = cmp.value(which, name)
        _within_reach(cmp, text, which, name, number)
        if OPS[op](value, number):
            held.append(f"{text.strip()} (it is {value:g})")
    return held


ONSETS = {"stability_onset_kph": "linear stability", "td_onset_kph": "time domain"}


def _within_reach(cmp: Comparison, text: str, which: str, name: str, number: float) -> None:
    """An onset none was found for, up to the speed its analysis reached, compared with a speed
    beyond that: the answer is unknown, an InputError that says how far it was analysed."""
    if name not in ONSETS or not cmp.reach_kph:
        return
    if which not in cmp.letters:  # a delta: one onset missing bounds it on one side only
        x, y = ("a", "b") if which == "delta" else ("a", which[6:])
        a_val, b_val = cmp.value(x, name), cmp.value(y, name)
        if np.isfinite(a_val) == np.isfinite(b_val):
            return  # both found, or both missing (the module's convention: they differ by 0)
        missing = y if np.isfinite(a_val) else x
        reach = cmp.reach_kph.get(missing, {}).get(ONSETS[name])
        if reach is None:
            return
        # b missing: delta >= reach - a; a missing: delta <= b - reach; unknown beyond that bound
        bound = reach - a_val if missing == y else b_val - reach
        beyond = number > bound if missing == y else number < bound
        if beyond:
            raise InputError(f"--fail-if {text!r}: {missing}'s {ONSETS[name]} found no onset up to {reach:g} kph, so "
                             f"the delta is only known to be {'at least' if missing == y else 'at most'} {bound:g} "
                             f"kph; whether it passes {number:g} is not known: compare within the analysed range, or "
                             "raise --margin-kph / the setup's sweep.margin_kph")
        return
    reach = cmp.reach_kph.get(which, {}).get(ONSETS[name])
    if reach is not None and not np.isfinite(cmp.value(which, name)) and number > reach:
        raise InputError(f"--fail-if {text!r}: {which}'s {ONSETS[name]} found no onset up to {reach:g} kph, the "
                         f"rule's range (top speed + margin); how it compares with {number:g} is not known: "
                         "compare within that range, or raise --margin-kph / the setup's sweep.margin_kph")
