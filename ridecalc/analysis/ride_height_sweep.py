"""Static ride-height sweep: what each front x rear static ride height buys and risks.

Every grid point is the base setup at other static ride heights (the decay reference follows the
static heights when it is ``static``, as in the paper). All points run as one batch: the
quasi-static solve at the reference speeds, the linear stability from 0 kph to past the top
speed, and the time-domain run of the setup's manoeuvre on its road (its own seed).

Recommendation: the most downforce at the decision speed (the last reference speed unless given)
among the points whose balance stays within the tolerance of the base setup's at every reference
speed and whose porpoising onset, in both analyses, is at least ``margin_kph`` above the top speed;
and the pick must still qualify with both static heights moved by ``rh_tolerance_mm`` either
way (its eight neighbours) and on every road of the seed ensemble. Those extra runs are spent
only on the candidates, best first, until one holds: they are what can change the decision.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ridecalc.analysis import aeromaps, risk, runs
from ridecalc.analysis.engines import InProcess, run_chunks
from ridecalc.analysis.wording import sides
from ridecalc.errors import InputError
from ridecalc.input.config import HalfCarSetup
from ridecalc.input.rule import Rule
from ridecalc.physics import car as carmod

from ridecalc.analysis.runs import STABILITY_STEP_KPH, stability_speeds  # noqa: F401 - their old home


@dataclass(frozen=True)
class Grid:
    front_mm: np.ndarray   # offsets (or absolute values when absolute)
    rear_mm: np.ndarray
    absolute: bool = False


def axis(spec, name: str) -> np.ndarray:
    """[start, stop, step] inclusive of stop."""
    start, stop, step = (float(x) for x in spec)
    if step <= 0 or stop < start:
        raise InputError(f"{name}: expected START:STOP:STEP with STEP > 0 and STOP >= START (found {start:g}:{stop:g}:{step:g})")
    n = int(np.floor((stop - start) / step + 1e-9)) + 1
    if n > 60:
        raise InputError(f"{name}: {n} values is more than the 60 a sweep axis allows")
    return start + step * np.arange(n)


@dataclass
class SweepResult:
    base: HalfCarSetup
    frh_mm: np.ndarray            # static heights of each point (P,)
    rrh_mm: np.ndarray
    d_front_mm: np.ndarray        # offsets from the base
    d_rear_mm: np.ndarray
    ref_kph: list[float]
    downforce_n: np.ndarray       # (P, R)
    drag_n: np.ndarray
    balance_pct: np.ndarray
    plank: np.ndarray             # (P,) plank contact at any reference speed
    stab_onset_kph: np.ndarray    # flutter onset of the linear analysis, NaN if none up to stab_max_kph
    stab_hz: np.ndarray
    stab_mode: list
    stab_divergence_kph: np.ndarray  # static divergence (snap-down or bottoming), NaN if none
    td: list                      # verdicts or None
    top_kph: float
    base_index: int
    decision_kph: float
    tolerance_pct: float
    base_balance_pct: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (R,) the base setup's own
    eligible: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    best: int = -1
    shape: tuple = (0, 0)
    margin_kph: float = 10.0
    rh_tolerance_mm: float = 1.0
    stab_max_kph: float = np.inf  # highest speed of the stability analysis
    td_max_kph: float = np.inf    # highest speed of the time-domain run
    checked: list = field(default_factory=list)   # candidates tried, best first: (point, passed, why)
    extra_runs: int = 0           # time-domain runs spent on the candidates
    seeds: int = 1
    objective: str = "downforce"  # or "laptime"
    lap_time_s: np.ndarray | None = None  # quasi-static lap time per point (objective laptime)
    varied_keys: list = field(default_factory=list)   # a study's keys (ridecalc.analysis.study), else none
    varied: np.ndarray | None = None                  # (P, keys) their values at each point
    sensitivity: list = field(default_factory=list)   # study.Sensitivity per figure and key
    coverage_warning: str | None = None  # the time domain stopped short of what the rule needs
    min_clearance_mm: float = 0.0        # the floor must stay above this (0: no plank contact)
    scenario_onsets: dict = field(default_factory=dict)   # candidate -> {scenario: onset [kph], NaN: none}
    min_rh_mm: np.ndarray | None = None  # (P, 2) lowest quasi-static FRH, RRH over the reference speeds
    laps_s: tuple | None = None          # the base's and the pick's quasi-static lap (the car names a track)
    ruled_out: list = field(default_factory=list)         # per point: why not the pick (a code; "" if not)
    ruled_out_detail: list = field(default_factory=list)  # ... and in words
    rule: Rule | None = None             # what the points were judged by (resolved for the base)
    base_exact: bool = True              # point base_index is the base itself (else only the nearest point)

    @property
    def balance_shift_pct(self) -> np.ndarray:
        return self.balance_pct - self.base_balance_pct[None, :]

    @property
    def td_onset_kph(self) -> np.ndarray:
        return np.array([v.onset_kph if v is not None and v.porpoising else np.nan for v in self.td])

    @property
    def onset_kph(self) -> np.ndarray:
        """The earlier of the two analyses' onsets (what the driver meets first), NaN for none."""
        return np.fmin(np.fmin(self.stab_onset_kph, self.stab_divergence_kph), self.td_onset_kph)

    @property
    def onset_source(self) -> list[str]:
        td = self.td_onset_kph
        out = []
        for i, o in enumerate(self.onset_kph):
            if not np.isfinite(o):
                out.append("")
            elif td[i] == o:
                out.append("time domain")
            else:
                out.append("linear" if self.stab_onset_kph[i] == o else "divergence")
        return out

    @property
    def reach_kph(self) -> float:
        """The highest speed both analyses looked at: no onset found means none up to here."""
        return min(self.stab_max_kph, self.td_max_kph)

    @property
    def onset_margin_kph(self) -> np.ndarray:
        """Onset minus the top speed; NaN when neither analysis finds an onset in its range."""
        return self.onset_kph - self.top_kph

    def lowest_mm(self) -> np.ndarray:
        """Each point's lowest ride height: quasi-static over the reference speeds (the top speed's
        included) and in the grid's time-domain run; -inf where the plank touches."""
        low = self.min_rh_mm.min(axis=1) if self.min_rh_mm is not None else np.full(self.frh_mm.size, np.inf)
        td = np.array([min(v.min_frh_mm, v.min_rrh_mm) if v is not None else np.inf for v in self.td])
        return np.where(self.plank, -np.inf, np.fmin(low, td))

    def porpoises(self) -> np.ndarray:
        """Porpoising below the top speed, by either verdict."""
        return np.nan_to_num(self.onset_kph, nan=np.inf) < self.top_kph


def recommend(score: np.ndarray, porpoises: np.ndarray, max_shift_pct: np.ndarray,
              tolerance_pct: float) -> tuple[np.ndarray, int]:
    """Eligible points (no porpoising, balance within the tolerance) and the index of the one
    with the highest score, e.g. downforce at the decision speed (-1 if none)."""
    eligible = ~porpoises & (max_shift_pct <= tolerance_pct + 1e-12)
    if not eligible.any():
        return eligible, -1
    return eligible, int(np.flatnonzero(eligible)[np.argmax(score[eligible])])


MAX_CANDIDATES = 8
STABILITY_CHUNK = 1000  # setups per stability batch (its eigenvectors: 0.1 GB per 1,000 setups)
TD_CHUNK = 256          # setups per time-domain batch (their traces: 0.15 GB per 256 on a 20 s ramp)


def run(base: HalfCarSetup, grid: Grid, rule: Rule, *, progress: Callable[[str, float], None] | None = None,
        engine=None, chunk_size: int = STABILITY_CHUNK, scenario: str | None = None) -> SweepResult:
    """Run the whole grid under ``rule`` (resolved for ``base``). ``progress(stage, fraction)`` is
    told how far it got. With ``scenario`` each grid point runs in that scenario of the setup (its
    changes applied to the point's own static heights), and the other scenarios are not checked."""
    f0, r0 = base.static_ride_height_mm.front, base.static_ride_height_mm.rear
    ff, rr = np.meshgrid(grid.front_mm, grid.rear_mm, indexing="ij")
    frh = ff.ravel() if grid.absolute else f0 + ff.ravel()
    rrh = rr.ravel() if grid.absolute else r0 + rr.ravel()
    if (frh <= 0).any() or (rrh <= 0).any():
        raise InputError(f"sweep: the grid reaches static ride heights <= 0 mm (front {frh.min():g}, rear {rrh.min():g})")
    setups = [carmod.with_static_heights(base, float(a), float(b)) for a, b in zip(frh, rrh)]
    # the grid point marked "base" is the one nearest to the base setup (on it with offset grids)
    base_index = int(np.argmin(np.hypot(frh - f0, rrh - r0)))
    if scenario is not None:
        from ridecalc.analysis import scenarios

        def within(s):
            return scenarios.apply(s, scenario).model_copy(update={"scenarios": {}})

        setups = _AsSet([within(s) for s in setups], frh, rrh)
        setups.base_statics = (f0, r0)
        base = within(base)
    return evaluate(base, setups, base_index, rule, progress=progress, shape=ff.shape, engine=engine,
                    chunk_size=chunk_size)


def evaluate(base: HalfCarSetup, setups: list, base_index: int, rule: Rule, *,
             progress: Callable[[str, float], None] | None = None, shape=None, engine=None,
             chunk_size: int = STABILITY_CHUNK, candidates: int = 0) -> SweepResult:
    """Every point of a study (setups differing from ``base`` in anything) under ``rule``: the
    points in chunks of ``chunk_size`` through ``engine`` (default: this process), then the
    candidates here, best first, until one holds (``candidates``: at most this many, 0 the
    sweep's MAX_CANDIDATES; -1 every eligible point, none taken as the pick: :func:`judge`)."""
    tick = progress or (lambda stage, frac: None)
    rule = rule if rule.resolved else rule.of(base)
    maps = aeromaps.load(base)
    _, base_qs = runs.solve([base], rule.speeds_kph, maps)
    speeds = stability_speeds(rule.top_speed_kph, rule.margin_kph)
    tick("points", 0.0)
    parts = run_chunks(engine or InProcess(), chunk_figures, setups, chunk_size,
                       (rule.speeds_kph, speeds, maps, rule.time_domain),
                       lambda done, total: tick(f"points {done}/{total}", 0.7 * done / total))
    res = _gathered(base, setups, base_index, rule, parts, 100 * base_qs.balance_front[0], float(speeds[-1]), shape)
    if rule.objective == "laptime":
        tick("lap times", 0.65)
        res.lap_time_s = _lap_times(setups, maps)
        score = -res.lap_time_s
    else:
        score = res.downforce_n[:, rule.decision_index]
    res.eligible = _screened(res, score)
    res.ruled_out, res.ruled_out_detail = _why_not(res, score)
    order = [int(i) for i in np.argsort(-score, kind="stable") if res.eligible[i]]
    tick("candidates", 0.7)
    every = candidates < 0
    order = order if every else order[:candidates or MAX_CANDIDATES]
    for n, cand in enumerate(order):
        res.scenario_onsets[cand] = {}
        passed, why, spent, seeds, code = _holds(base, setups[cand], rule, speeds, maps, res.base_balance_pct,
                                                 res.scenario_onsets[cand])
        res.extra_runs += spent
        res.seeds = seeds
        res.checked.append((cand, passed, why))
        res.ruled_out[cand], res.ruled_out_detail[cand] = code, why or ("holds" if every else "recommended")
        tick("candidates", 0.7 + 0.3 * (n + 1) / len(order))
        if passed and not every:
            res.best = cand
            break
    _laps_and_words(res, setups, maps)
    tick("done", 1.0)
    return res


def _gathered(base, setups, base_index: int, rule: Rule, parts: list, base_bal, stab_max_kph: float,
              shape) -> SweepResult:
    """The chunks' figures as one result, each point at its static heights and offsets."""
    f0, r0 = getattr(setups, "base_statics", (base.static_ride_height_mm.front, base.static_ride_height_mm.rear))
    if hasattr(setups, "static_heights"):  # a study's lazy setups, or a grid in a scenario
        frh, rrh = setups.static_heights()
    else:
        frh = np.array([s.static_ride_height_mm.front for s in setups], float)
        rrh = np.array([s.static_ride_height_mm.rear for s in setups], float)
    fz, drag, bal, plank, onset, hz, div = (np.concatenate([getattr(p, k) for p in parts]) for k in (
        "downforce_n", "drag_n", "balance_front", "plank", "onset_kph", "hz", "divergence_kph"))
    modes = [m for p in parts for m in p.modes]
    td = [v for p in parts for v in p.td] if rule.time_domain else [None] * len(setups)
    td_max = max(p.td_max_kph for p in parts) if rule.time_domain else np.inf
    res = SweepResult(base, frh, rrh, frh - f0, rrh - r0, rule.speeds_kph, fz, drag, 100 * bal, plank, onset, hz,
                      modes, div, td, rule.top_speed_kph, base_index, float(rule.decision_kph),
                      rule.balance_tolerance_pct, base_bal, shape=shape, margin_kph=rule.margin_kph,
                      rh_tolerance_mm=rule.rh_tolerance_mm, stab_max_kph=stab_max_kph, td_max_kph=td_max,
                      min_clearance_mm=rule.min_clearance_mm, rule=rule, objective=rule.objective)
    res.min_rh_mm = np.concatenate([p.min_rh_mm for p in parts])
    return res


def _screened(res: SweepResult, score: np.ndarray) -> np.ndarray:
    """The points that pass the rule on their own figures (both analyses' onsets past the top speed
    plus the margin, the balance, the clearance), before the candidate checks."""
    clear = res.top_kph + res.margin_kph
    # porpoising, for the rule, is an onset short of the top speed plus the margin
    ok, _ = recommend(score, _short_of(res.onset_kph, clear), np.abs(res.balance_shift_pct).max(axis=1),
                      res.tolerance_pct)
    if res.rule.time_domain:  # "no onset found" clears a point only where the run reached the speed the rule needs
        from ridecalc.analysis import coverage

        res.coverage_warning = coverage.short_of(
            res.td_max_kph, clear, "the time domain's manoeuvre",
            f"a ramp to {clear:g} kph or more: manoeuvre.to_kph, or no manoeuvre for the default ramp")
        if res.coverage_warning:
            ok = np.zeros_like(ok)
    return ok & (res.lowest_mm() > res.min_clearance_mm)  # the floor's clearance: 0, no plank contact


def _laps_and_words(res: SweepResult, setups, maps) -> None:
    """The pick's lap against the base's (where the car names a track), and why each eligible point
    that was never checked is not the pick."""
    if res.best >= 0 and res.base.lap.track is not None:
        if res.lap_time_s is not None:
            res.laps_s = (float(res.lap_time_s[res.base_index]), float(res.lap_time_s[res.best]))
        else:
            t = _lap_times([setups[res.base_index], setups[res.best]], maps)
            res.laps_s = (float(t[0]), float(t[1]))
    for i in np.flatnonzero(res.eligible):
        if res.ruled_out_detail[i] == "eligible":  # never checked: the pick came first, or none held
            res.ruled_out_detail[i] = ("eligible, not checked: the pick scores higher" if res.best >= 0 else
                                       f"eligible, not checked (the best {MAX_CANDIDATES} candidates were)")


RULED_OUT = ("onset", "margin", "coverage", "clearance", "balance", "tolerance", "seeds", "risk")  # and "" (not ruled out)


def _why_not(res: SweepResult, score: np.ndarray) -> tuple[list[str], list[str]]:
    """Each point's reason not to be the pick, from the grid's figures (the candidate checks add
    theirs): a short code and its words. An eligible point not yet checked is not ruled out."""
    clear = res.top_kph + res.margin_kph
    onset, source = res.onset_kph, res.onset_source
    shift = np.abs(res.balance_shift_pct)
    lowest = res.lowest_mm()
    codes, words = [], []
    for i in range(onset.size):
        if np.isfinite(onset[i]) and onset[i] < res.top_kph:
            codes.append("onset")
            words.append(f"porpoises from {sides(onset[i], res.top_kph)} kph ({source[i]}), below the top speed "
                         f"{res.top_kph:g}")
        elif np.isfinite(onset[i]) and onset[i] < clear - 1e-9:
            codes.append("margin")
            over = sides(onset[i] - res.top_kph, res.margin_kph)
            words.append(f"onset {sides(onset[i], clear)} kph ({source[i]}): {'' if over[0] == '-' else '+'}{over} kph "
                         "over the top "
                         f"speed, {res.margin_kph:g} needed")
        elif res.coverage_warning:
            codes.append("coverage")
            words.append(f"the time domain reached {res.td_max_kph:.0f} kph, not the {clear:g} the rule needs")
        elif lowest[i] <= res.min_clearance_mm:
            codes.append("clearance")
            words.append(f"the floor comes down to {sides(lowest[i], res.min_clearance_mm, 1)} mm (needs more than "
                         f"{res.min_clearance_mm:g})"
                         if np.isfinite(lowest[i]) else "the plank touches the ground")
        elif shift[i].max() > res.tolerance_pct + 1e-12:
            j = int(np.argmax(shift[i]))
            codes.append("balance")
            moved = res.balance_shift_pct[i, j]
            shown = sides(abs(moved), res.tolerance_pct, 2)
            words.append(f"balance moves {'-' if moved < 0 else '+'}{shown} %-points at {res.ref_kph[j]:g} kph "
                         f"(tolerance {res.tolerance_pct:g})")
        else:
            codes.append("")
            words.append("eligible")
    return codes, words


def _lap_times(setups, maps) -> np.ndarray:
    """Quasi-static lap time of every point on the base's track (one solve for the whole grid).
    The candidates clear the onset by the margin, so porpoising would cost them nothing."""
    from ridecalc.analysis import lap_time
    from ridecalc.analysis import point_mass_lap as lapmod

    setups = list(setups)
    track = lap_time.track_of(setups[0])
    _, res = runs.solve(setups, lap_time.GRID_KPH, maps)
    out = np.full(len(setups), np.nan)
    for i, s in enumerate(setups):
        car = lap_time.car_from(s, res, i)
        if car is not None:
            out[i] = lapmod.lap(track, car).lap_time_s
    return out


class _AsSet(list):
    """A grid's setups in a scenario, reported at the static heights they are set to (the pad's, at
    the setup's own fuel and wear), not the scenario's."""

    def __init__(self, setups, frh, rrh):
        super().__init__(setups)
        self.frh, self.rrh = frh, rrh

    def static_heights(self):
        return self.frh, self.rrh


@dataclass
class ChunkFigures:
    """What a chunk of points gives the rule: per point, at the reference speeds and over speed."""

    downforce_n: np.ndarray      # (P, R)
    drag_n: np.ndarray
    balance_front: np.ndarray
    plank: np.ndarray            # (P,)
    onset_kph: np.ndarray
    hz: np.ndarray
    modes: list
    divergence_kph: np.ndarray
    td: list                     # verdicts (empty without the time domain)
    td_max_kph: float
    min_rh_mm: np.ndarray | None = None  # (P, 2) lowest quasi-static FRH, RRH over the reference speeds


def chunk_figures(setups: list, ref: list[float], speeds: np.ndarray, maps, time_domain: bool) -> ChunkFigures:
    """One chunk of a study: the quasi-static solve at the reference speeds, the linear stability
    in batches of STABILITY_CHUNK and the time domain in batches of TD_CHUNK (their memory is per
    point: eigenvectors, traces). A pure function of its arguments: any engine gives the same."""
    setups = list(setups)  # a study's lazy chunk is built here, on whichever machine runs it
    qsres = _quasi_static(setups, ref, maps)
    st = [_stability(setups[i:i + STABILITY_CHUNK], speeds, maps) for i in range(0, len(setups), STABILITY_CHUNK)]
    onset, hz, div = (np.concatenate([p[j] for p in st]) for j in (0, 1, 3))
    td, td_max = [], np.inf
    if time_domain:
        for i in range(0, len(setups), TD_CHUNK):
            out = runs.simulate(setups[i:i + TD_CHUNK], maps, seeds=1)
            td += out.verdicts
            td_max = float(out.sim.speed_kph.max())
    low = np.stack([qsres["frh"].min(axis=1), qsres["rrh"].min(axis=1)], axis=1) / 1e-3
    return ChunkFigures(qsres["aero_f"] + qsres["aero_r"], qsres["drag"], qsres.balance_front,
                        qsres.plank_contact.any(axis=1), onset, hz, [m for p in st for m in p[2]], div, td, td_max,
                        low)


def _quasi_static(setups, ref, maps):
    _, qsres = runs.solve(setups, ref, maps)
    runs.check_converged(qsres, setups)
    return qsres


def _stability(setups, speeds, maps):
    """Flutter onset, its frequency and mode, and the static divergence speed, per setup."""
    st, _ = runs.stability_of(setups, speeds, maps, bottoming_ends=True)
    return st.onset_kph, st.onset_hz, st.onset_mode, st.divergence_kph


def _short_of(onset_kph, clear_kph: float) -> np.ndarray:
    """An onset (NaN: none found) before ``clear_kph``."""
    return np.nan_to_num(onset_kph, nan=np.inf) < clear_kph - 1e-9


@dataclass
class LinearCheck:
    """One candidate's neighbours (+-tolerance) and scenarios, checked without the time domain."""

    passed: bool
    why: str
    code: str
    group: list           # the candidate, its neighbours, its scenarios
    hood: list
    offs: list
    names: list
    onsets: dict          # scenario -> linear onset [kph] (NaN: none)

    def where(self, i: int) -> str:
        if i == 0:
            return "itself"
        if i <= len(self.offs):
            return f"at {self.offs[i - 1][0]:+g}/{self.offs[i - 1][1]:+g} mm"
        return f"in scenario {self.names[i - 1 - len(self.offs)]}"

    def code_of(self, i: int) -> str:
        return f"scenario:{self.names[i - 1 - len(self.offs)]}" if i > len(self.offs) else "tolerance"


def neighbours(cand, rule: Rule) -> tuple[list, list, list]:
    """What a candidate must hold with: the eight (front, rear) offsets of the rule's height
    tolerance either way (none when it is 0), the setups at them, and the candidate in each of its
    scenarios (none when the rule leaves them out)."""
    from ridecalc.analysis import scenarios

    tol_mm = rule.rh_tolerance_mm
    d = (-tol_mm, 0.0, tol_mm)
    offs = [(df, dr) for df in d for dr in d if (df, dr) != (0.0, 0.0)] if tol_mm > 0 else []
    f, r = cand.static_ride_height_mm.front, cand.static_ride_height_mm.rear
    return (offs, [carmod.with_static_heights(cand, f + df, r + dr) for df, dr in offs],
            scenarios.all_of(cand) if rule.scenarios else [])


def linear_holds(cands: list, rule: Rule, speeds, maps, base_bal, *, strict: bool = True) -> list[LinearCheck]:
    """The quasi-static and linear part of :func:`_holds` for many candidates in one batch: the
    balance and clearance of each one's neighbours and scenarios, then their stability. A
    neighbour without an equilibrium at a reference speed is an error (``strict``), else rules
    its candidate out."""
    ref, clear_kph, tolerance_pct = rule.speeds_kph, rule.clear_kph, rule.balance_tolerance_pct
    tol_mm, clearance_mm = rule.rh_tolerance_mm, rule.min_clearance_mm
    out, others, span = [], [], []
    for cand in cands:
        offs, hood, scen = neighbours(cand, rule)
        c = LinearCheck(True, "", "", [], hood, offs, list(cand.scenarios) if rule.scenarios else [], {})
        c.group = [cand] + hood + scen
        if any(s.static_ride_height_mm.front <= 0 or s.static_ride_height_mm.rear <= 0 for s in hood):
            c.passed, c.why, c.code = False, f"a static height {tol_mm:g} mm lower is <= 0 mm", "tolerance"
        elif len(c.group) > 1:
            span.append((len(out), len(others), len(c.group) - 1))
            others += c.group[1:]
        out.append(c)
    if not others:
        return out
    if strict:
        qsres = _quasi_static(others, ref, maps)
        good = np.ones(len(others), bool)
    else:
        _, qsres = runs.solve(others, ref, maps)
        good = runs.usable(qsres).all(axis=1)
    shift = np.abs(100 * qsres.balance_front - base_bal[None, :]).max(axis=1)
    low = np.where(qsres.plank_contact.any(axis=1), -np.inf,
                   np.minimum(qsres["frh"].min(axis=1), qsres["rrh"].min(axis=1)) / 1e-3)
    for c, a, n in span:
        chk = out[c]
        bad = np.flatnonzero(~good[a:a + n])
        if bad.size:
            chk.passed, chk.code = False, chk.code_of(bad[0] + 1)
            chk.why = f"no quasi-static equilibrium at a reference speed {chk.where(bad[0] + 1)}"
            continue
        bad = np.flatnonzero(shift[a:a + n] > tolerance_pct + 1e-12)
        if bad.size:
            chk.passed, chk.code = False, chk.code_of(bad[0] + 1)
            chk.why = f"balance moves {sides(shift[a + bad[0]], tolerance_pct, 2)} %-points {chk.where(bad[0] + 1)}"
            continue
        bad = np.flatnonzero(low[a:a + n] <= clearance_mm)
        if bad.size:
            chk.passed = False
            chk.code = "clearance" if bad[0] < len(chk.hood) else chk.code_of(bad[0] + 1)
            chk.why = (f"the floor comes down to {sides(low[a + bad[0]], clearance_mm, 1)} mm {chk.where(bad[0] + 1)} "
                       "(quasi-static)")
    need = [(c, a, n) for c, a, n in span if out[c].passed]
    if not need:
        return out
    pick = np.concatenate([np.arange(a, a + n) for _, a, n in need])
    hs = _stability([others[i] for i in pick], speeds, maps)
    lin = np.fmin(hs[0], hs[3])
    at = 0
    for c, a, n in need:
        chk = out[c]
        onset = np.concatenate([[np.nan], lin[at:at + n]])
        at += n
        chk.onsets = {nm: float(o) for nm, o in zip(chk.names, onset[1 + len(chk.hood):])}
        bad = np.flatnonzero(_short_of(onset, clear_kph))
        if bad.size:
            chk.passed, chk.code = False, chk.code_of(bad[0])
            chk.why = f"porpoises from {sides(onset[bad[0]], clear_kph)} kph {chk.where(bad[0])} (linear)"
    return out


def risk_over(cand, rule: Rule, maps) -> str:
    """Why ``cand``'s risk of an onset below top speed + margin exceeds ``rule.max_risk`` over its
    ``uncertainty:`` section (:data:`ridecalc.analysis.risk.RULE_SAMPLES` samples, seed 0), or "" when
    it does not (or the rule or the setup sets no bound)."""
    if rule.max_risk is None or getattr(cand, "uncertainty", None) is None:
        return ""
    r = risk.analyse(cand, rule, samples=risk.RULE_SAMPLES, seed=0, indices=False, maps=maps)
    if r.probability <= rule.max_risk + 1e-12:
        return ""
    lo, hi = r.ci95
    return (f"risk {100 * r.probability:.1f} % (95 % interval {100 * lo:.1f} to {100 * hi:.1f} %) of an onset below "
            f"{r.clear_kph:g} kph over its uncertainty, more than the max risk {100 * rule.max_risk:g} %")


def _holds(base, cand, rule: Rule, speeds, maps, base_bal, onsets: dict | None = None):
    """Does a candidate still qualify with both static heights moved by ``tol_mm`` either way, in
    each of the setup's scenarios (fuel loads, plank wear) and on every road of the seed ensemble?
    Returns (passed, why not, runs spent, roads, code); ``onsets`` gets each scenario's onset.

    Cheapest first: the neighbours' and scenarios' balance and clearance (quasi-static), then their
    linear stability (:func:`linear_holds`), then (``rule.max_risk``, with an ``uncertainty:``
    section) its risk (:func:`risk_over`), and only when those hold the time domain of all of them
    on every road."""
    check = linear_holds([cand], rule, speeds, maps, base_bal)[0]
    if onsets is not None:
        onsets.update(check.onsets)
    if not check.passed:
        return False, check.why, 0, 1, check.code
    too_risky = risk_over(cand, rule, maps)
    if too_risky:
        return False, too_risky, 0, 1, "risk"
    group, names, hood, where, code = check.group, check.names, check.hood, check.where, check.code_of
    clear_kph, clearance_mm = rule.clear_kph, rule.min_clearance_mm
    if not rule.time_domain:
        return True, "", 0, 1, ""
    seeds = len(runs.road_seeds(base))
    out = runs.simulate(group, maps)
    spent = len(out.runs) - 1  # the candidate's own seed was run with the grid
    td = np.array([v.onset_kph if v.porpoising else np.nan for v in out.verdicts])
    if onsets is not None:
        onsets.update({n: float(np.fmin(onsets.get(n, np.nan), o)) for n, o in zip(names, td[1 + len(hood):])})
    bad = np.flatnonzero(_short_of(td, clear_kph))
    if bad.size:
        # its own first road ran with the grid: failing itself is another road's doing
        why = "seeds" if bad[0] == 0 else code(bad[0])
        return (False, f"porpoises from {sides(td[bad[0]], clear_kph)} kph {where(bad[0])} (time domain)", spent,
                seeds, why)
    low = np.array([min(v.min_frh_mm, v.min_rrh_mm) for v in out.verdicts])
    bad = np.flatnonzero(low <= clearance_mm)
    if bad.size:
        return (False, f"the floor comes down to {sides(low[bad[0]], clearance_mm, 1)} mm {where(bad[0])} (time "
                "domain, on one of "
                f"{seeds} roads; --min-clearance-mm {clearance_mm:g})", spent, seeds,
                "clearance" if bad[0] <= len(hood) else code(bad[0]))
    return True, "", spent, seeds, ""


# --- the quarter car: one static height ----------------------------------------------------------
@dataclass
class QuarterSweep:
    """A quarter car's static ride heights by the sweep's rule (no balance: one ride height)."""

    base: object
    heights_mm: np.ndarray
    ref_kph: list
    decision_kph: float
    top_kph: float
    margin_kph: float
    rh_tolerance_mm: float
    min_clearance_mm: float
    downforce_n: np.ndarray        # (P, R)
    lowest_mm: np.ndarray          # (P,) lowest quasi-static ride height over the reference speeds (-inf: plank)
    stab_onset_kph: np.ndarray     # flutter or divergence, NaN: none up to stab_max_kph
    td_onset_kph: np.ndarray       # NaN: none (or no time domain)
    stab_max_kph: float
    td_max_kph: float
    base_index: int
    eligible: np.ndarray
    ruled_out: list
    best: int = -1
    checked: list = field(default_factory=list)
    coverage_warning: str | None = None
    seeds: int = 1

    @property
    def onset_kph(self) -> np.ndarray:
        return np.fmin(self.stab_onset_kph, self.td_onset_kph)


def quarter_run(base, heights_mm, rule: Rule, *, progress=None) -> QuarterSweep:
    """Each static height of a quarter car through the sweep's rule: the most downforce at the
    decision speed among the heights whose onset (linear and time domain) clears the top speed by
    the margin and whose floor stays above the clearance; the pick must still qualify with its
    height ``rh_tolerance_mm`` either way, in every scenario and on every road."""
    from ridecalc.analysis import coverage

    tick = progress or (lambda stage, frac: None)
    rule = rule if rule.resolved else rule.of(base)
    top_kph, clear, min_clearance_mm = rule.top_speed_kph, rule.clear_kph, rule.min_clearance_mm
    # the base's own height is always a point: "against the base" is the base
    heights = np.unique(np.append(np.asarray(heights_mm, float), float(base.static_ride_height_mm)))
    if (heights <= 0).any():
        raise InputError(f"sweep: static ride heights must be > 0 mm (found {heights.min():g})")
    setups = [_at_height(base, h) for h in heights]
    figures = _QuarterFigures(rule)
    tick("heights", 0.1)
    fz, low, stab = figures(setups)
    td = np.full(heights.size, np.nan)
    td_max, warning = np.inf, None
    if rule.time_domain:
        out = runs.simulate(setups, seeds=1)
        td = np.array([v.onset_kph if v.porpoising else np.nan for v in out.verdicts])
        td_max = float(out.sim.speed_kph.max())
        warning = coverage.short_of(td_max, clear, "the time domain's manoeuvre",
                                    f"a ramp to {clear:g} kph or more: manoeuvre.to_kph, or --margin-kph")
    onset = np.fmin(stab, td)
    ok = ~_short_of(onset, clear) & (low > min_clearance_mm) & (not warning)
    why = []
    for i in range(heights.size):
        if np.isfinite(onset[i]) and onset[i] < clear - 1e-9:
            why.append("onset" if onset[i] < top_kph else "margin")
        elif warning:
            why.append("coverage")
        elif low[i] <= min_clearance_mm:
            why.append("clearance")
        else:
            why.append("")
    res = QuarterSweep(base, heights, rule.speeds_kph, float(rule.decision_kph), top_kph, rule.margin_kph,
                       rule.rh_tolerance_mm, min_clearance_mm, fz, low, stab, td, float(figures.speeds[-1]), td_max,
                       int(np.argmin(np.abs(heights - base.static_ride_height_mm))), ok, why, coverage_warning=warning)
    tick("candidates", 0.6)
    seeds = 1
    for cand in [int(i) for i in np.argsort(-fz[:, rule.decision_index], kind="stable") if ok[i]][:MAX_CANDIDATES]:
        held, said, roads = _quarter_holds(base, setups[cand], rule, figures)
        seeds = roads or seeds  # the roads of the last time-domain check
        res.checked.append((cand, held, said))
        res.seeds = seeds
        if held:
            res.best = cand
            break
        res.ruled_out[cand] = "tolerance" if "at " in said else "seeds" if "another road" in said else "scenario"
    tick("done", 1.0)
    return res


def _at_height(s, h):
    return s.model_copy(update={"static_ride_height_mm": float(h)})


class _QuarterFigures:
    """A quarter car's figures under a rule, one batch: downforce at the rule's speeds, its lowest
    ride height (-inf: plank contact or no equilibrium) and its linear onset (flutter or divergence)."""

    def __init__(self, rule: Rule):
        self.ref = rule.speeds_kph
        self.speeds = stability_speeds(rule.top_speed_kph, rule.margin_kph)

    def __call__(self, group):
        _, qsres = runs.solve(group, self.ref)
        good = runs.usable(qsres).all(axis=1)
        low = np.where(qsres.plank_contact.any(axis=1), -np.inf, qsres["rh"].min(axis=1) / 1e-3)
        st, _ = runs.stability_of(group, self.speeds, bottoming_ends=True)
        return qsres["aero"], np.where(good, low, -np.inf), np.fmin(st.onset_kph, st.divergence_kph)


def _quarter_holds(base, cand, rule: Rule, figures: _QuarterFigures) -> tuple[bool, str, int]:
    """A quarter car's candidate with its height the tolerance either way and in each scenario:
    linear, then on every road in the time domain. Returns (held, why not, roads run: 0 without the
    time domain)."""
    from ridecalc.analysis import scenarios

    clear, tol = rule.clear_kph, rule.rh_tolerance_mm
    h = cand.static_ride_height_mm
    others = [_at_height(cand, h + d) for d in (-tol, tol)] if tol > 0 else []
    names = [f"at {d:+g} mm" for d in (-tol, tol)][:len(others)]
    if rule.scenarios:
        others += scenarios.all_of(cand)
        names += [f"in scenario {n}" for n in cand.scenarios]
    if others:
        _, olow, ostab = figures(others)
        bad = np.flatnonzero(_short_of(ostab, clear) | (olow <= rule.min_clearance_mm))
        if bad.size:
            return False, (f"porpoises from {sides(ostab[bad[0]], clear)} kph {names[bad[0]]} (linear)" if _short_of(
                ostab[bad[:1]], clear)[0] else
                f"the floor comes down to {sides(olow[bad[0]], rule.min_clearance_mm, 1)} mm {names[bad[0]]}"), 0
    if not rule.time_domain:
        return True, "", 0
    out = runs.simulate([cand] + others)
    seeds = len(runs.road_seeds(base))
    tdo = np.array([v.onset_kph if v.porpoising else np.nan for v in out.verdicts])
    bad = np.flatnonzero(_short_of(tdo, clear))
    if bad.size:
        return False, (f"porpoises from {sides(tdo[bad[0]], clear)} kph " + (["itself, on another road"] + names)[bad[0]]
                       + " (time domain)"), seeds
    return True, "", seeds
