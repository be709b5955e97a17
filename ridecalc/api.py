"""The Python API: the commands' computations as functions returning frozen result objects.

    import ridecalc
    s = ridecalc.load_setup("configs/setup2_porpoising.yaml")
    r = ridecalc.solve(s, speeds_kph=range(0, 291, 10))
    r.frh_mm, r.downforce_n            # numpy arrays, one value per speed, units in the names
    r.to_rows()                        # list of dicts (what -f csv/json writes)
    r.to_pandas()                      # a DataFrame (pandas only when installed)

Every result carries the same rows the command line prints, so a notebook and ``-f csv`` never
disagree. Each column is an attribute named as in the CSV (``frh_mm``, ``onset_kph``, ...);
``summary`` holds the figures a command prints under its table.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ridecalc.input.config import Setup
from ridecalc.input.rule import Rule  # noqa: F401 - ridecalc.Rule


def __getattr__(name: str):
    if name == "Verdict":  # ridecalc.Verdict, without loading the analyses at import
        from ridecalc.analysis.verdict import Verdict

        return Verdict
    raise AttributeError(f"module 'ridecalc.api' has no attribute {name!r}")


@dataclass(frozen=True)
class Result:
    """Named columns of one command's output (arrays) plus its summary figures; ``report`` is what
    the command line renders (table, CSV, JSON), ``extra`` its other outputs by name (``trace``,
    ``vs_log``), ``failure`` why a partial result is partial."""

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple, ...]
    summary: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    kind: str = ""
    _payload: tuple = field(default=(), repr=False, compare=False)
    report: object = field(default=None, repr=False, compare=False)
    extra: dict = field(default_factory=dict, repr=False, compare=False)
    failure: str | None = None
    data: object = field(default=None, repr=False, compare=False)  # the analysis' own result object

    def column(self, name: str) -> np.ndarray:
        """A column by its name as in the CSV (``"frh_mm"``, ``"suspension.rear.spring_n_per_mm"``):
        bool when every value is a truth value, float (NaN where a number is missing) when every
        value is a number or missing, else objects."""
        cols = object.__getattribute__(self, "columns")
        if name not in cols:
            raise KeyError(f"{type(self).__name__} has no column {name!r} (columns: {', '.join(cols)})")
        i = cols.index(name)
        values = [r[i] for r in object.__getattribute__(self, "rows")]
        if values and all(isinstance(v, (bool, np.bool_)) for v in values):
            return np.array(values, dtype=bool)
        if all(v is None or (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)))
               for v in values):
            return np.array([np.nan if v is None else float(v) for v in values], dtype=float)
        return np.asarray(values, dtype=object)

    def __getitem__(self, name: str) -> np.ndarray:
        """``r["suspension.rear.spring_n_per_mm"]``: the column (see :meth:`column`)."""
        return self.column(name)

    def __getattr__(self, name: str):
        """A column as an attribute: its CSV name, with ``__`` for each dot of a dotted one
        (``r.suspension__rear__spring_n_per_mm``)."""
        cols = object.__getattribute__(self, "columns")
        for candidate in (name, name.replace("__", ".")):
            if candidate in cols:
                return self.column(candidate)
        raise AttributeError(f"{type(self).__name__} has no column or attribute {name!r} "
                             f"(columns: {', '.join(cols)})")

    def __dir__(self):
        return sorted(set(super().__dir__()) | {c.replace(".", "__") for c in self.columns})

    def to_rows(self) -> list[dict]:
        """One dict per row, keyed by column name (the values of ``-f json``: a missing number is None)."""
        from ridecalc.output.report import _clean

        return [{c: _clean(v) for c, v in zip(self.columns, r)} for r in self.rows]

    def to_pandas(self):
        """The rows as a pandas DataFrame (needs pandas), typed: a column of numbers is float64
        with NaN where one is missing, never objects holding None."""
        try:
            import pandas as pd
        except ImportError:
            from ridecalc import install
            from ridecalc.errors import InputError

            raise InputError(f"to_pandas() needs pandas: {install.hint('pandas')}") from None
        return pd.DataFrame({c: self.column(c) for c in self.columns}, columns=list(self.columns))

    def plot(self, path: str | Path) -> Path:
        """Draw the command's picture to ``path`` (.png, .pdf, .svg; needs matplotlib)."""
        from ridecalc.output import plots

        if not self._payload:
            raise TypeError(f"{type(self).__name__} has no picture")
        picture, args, kwargs = self._payload
        getattr(plots, picture)(*args, Path(path), **kwargs)
        return Path(path)


def _result(rep, kind: str, picture: tuple = (), table=None, failure: str | None = None, data=None,
            **extra) -> Result:
    """A result whose columns are ``table``'s rows (default: the report's own; a key/value report's
    rows then become the summary); ``extra`` holds the other outputs by name."""
    table = rep if table is None else table
    summary = dict(rep.summary) if table is rep else {k: v for k, v in rep.rows} | rep.summary
    summary = _plain(summary)
    return Result(rep.title, tuple(table.columns), tuple(tuple(r) for r in table.rows), summary, tuple(rep.notes),
                  kind, picture, rep, extra, failure, data)


def _plain(x):
    """Plain Python numbers, strings, lists and dicts (numpy scalars and arrays converted)."""
    if isinstance(x, dict):
        return {str(k) if not isinstance(k, (int, float, str)) else k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


def set_values(setup, values: dict) -> Setup:
    """A new setup with the dotted keys of ``values`` set (the keys of ``--vary``:
    ``"suspension.rear.spring_n_per_mm"``, ``"aero.wings.0.angle_deg"``), validated like a file;
    an unknown key, a key that is not a number or a value the car cannot take is an error naming it.

        stiffer = ridecalc.set_values(s, {"suspension.rear.spring_n_per_mm": 600, "static_ride_height_mm.rear": 38})
    """
    from ridecalc.analysis import setups
    from ridecalc.errors import InputError
    from ridecalc.input import keys

    s = _setup(setup)
    if not isinstance(values, dict) or not values:
        raise InputError("set_values: expected a mapping {dotted.key: number}")
    data = s.model_dump()
    for key, v in values.items():
        keys.number_at(data, str(key), f"set_values {key!r}")
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise InputError(f"set_values {key!r}: expected a number, not {v!r}")
    return setups.with_values(s, {str(k): float(v) for k, v in values.items()}, s.name, said="set_values at")


def load_setup(path: str | Path) -> Setup:
    """Read and validate a setup (and its car and maps' paths); raises ``InputError`` naming each problem.

        s = ridecalc.load_setup("configs/setup2_porpoising.yaml")
        s.static_ride_height_mm.front    # 14.0 [mm]
    """
    from ridecalc.analysis import setups

    return setups.load_setup(path)


def _setup(setup) -> Setup:
    return setup if not isinstance(setup, (str, Path)) else load_setup(setup)


def _speeds(setup, speeds_kph) -> list[float]:
    from ridecalc.input.config import speeds_of

    return speeds_of(setup) if speeds_kph is None else [float(v) for v in speeds_kph]


def with_road(setup, seed: int | None = None, roughness: float | None = None, seeds: int | None = None):
    """The setup with its road roughness seed, scale or ensemble size replaced (None keeps it)."""
    from ridecalc.analysis import setups

    return setups.with_road(_setup(setup), seed, roughness, seeds)


def _axles(s) -> tuple[str, ...]:
    from ridecalc.analysis import runs

    return ("frh",) if runs.is_quarter(s) else ("frh", "rrh")


def _vs_log(s, model_at, what: str):
    """When the manoeuvre is a log: the logged run, and with ride-height channels the model
    against them per speed bin (a report). ``model_at(run)`` gives the logged speeds [kph] and the
    model's ride heights [mm] at each logged sample."""
    from ridecalc.analysis import logs
    from ridecalc.output import report

    if s.manoeuvre.type != "log":
        return None, None
    run = logs.load(s.manoeuvre)
    if not run.has_ride_heights:
        return run, None
    speed_kph, model = model_at(run)
    logged = {a: v for a, v in (("frh", run.frh_mm), ("rrh", run.rrh_mm)) if v is not None and a in model}
    cmp = logs.compare(speed_kph, model, logged, run.file)
    return run, report.log_comparison_report(s.name, cmp, run, what)


def solve(setup, speeds_kph=None, partial: bool = False) -> Result:
    """Quasi-static ride heights, loads, balance and efficiency at each speed [kph] (``ridecalc
    solve``); against the logged ride heights (``extra["vs_log"]``) when the manoeuvre is a log.
    A speed that does not converge raises ``ConvergenceError``; with ``partial`` the result holds
    the speeds that did and says why in ``failure``.

        r = ridecalc.solve(s, speeds_kph=range(0, 291, 10))
        r.frh_mm, r.downforce_n, r.balance_front_pct    # one value per speed [mm, N, %]
    """
    from ridecalc.analysis import runs
    from ridecalc.errors import ConvergenceError
    from ridecalc.output import report

    s = _setup(setup)
    sp = _speeds(s, speeds_kph)
    batch, res = runs.solve([s], sp)
    ok = runs.usable(res)[0]
    failure = (None if ok.all() else runs.convergence_message(s, res) if not res.converged[0].all()
               else runs.implausible_message(s, res))
    if failure and not partial:
        raise ConvergenceError(failure)
    rep = report.quarter_solve_report(s.name, batch, res) if runs.is_quarter(s) else report.solve_report(
        s.name, batch, res)
    if failure:
        rep = report.only_rows(rep, ok)
    run, vs = _vs_log(s, lambda run: (run.v_m_s * 3.6, {
        a: np.interp(run.v_m_s * 3.6, sp, res[a][0] / 1e-3, left=np.nan, right=np.nan) for a in _axles(s)}),
        "quasi-static")
    if vs is not None:
        rep.summary["vs_log"] = report.to_document(vs)
    picture = () if runs.is_quarter(s) or failure else ("solve_plot", (s.name, res), {"maps": batch.maps, "log": run})
    return _result(rep, "solve", picture, vs_log=vs, failure=failure, data=res)


def stability(setup, speeds_kph=None, kerb: bool = False) -> Result:
    """Modes (frequency [Hz], damping ratio) at each speed and the onset (``ridecalc stability``);
    ``kerb``: also the smallest kerb that sets off porpoising at each stable speed.

        st = ridecalc.stability(s)
        st.summary["onset_kph"], st.summary["onset_hz"]   # 249 kph, 6.6 Hz for #2
    """
    from ridecalc.analysis import runs
    from ridecalc.output import report

    s = _setup(setup)
    sp = _speeds(s, speeds_kph)
    st, qsres = runs.stability_of([s], sp)
    kerb_mm = runs.kerb_column(s, st) if kerb else None
    first = {} if runs.is_quarter(s) else qsres.first_bump_contact(0)
    bumps = {axle: float(qsres.speed_kph[i]) for axle, i in first.items()}
    rep = report.stability_report(s.name, st, kerb_mm=kerb_mm)
    _cover(rep, min(sp), max(sp), s.top_speed_kph, "the stability analysis", "linear stability",
           f"extend speeds_kph or --speeds to {s.top_speed_kph:g} kph")
    return _result(rep, "stability", ("stability_plot", (s.name, st), {"bump_kph": bumps, "kerb_mm": kerb_mm}),
                   data=st)


def _cover(rep, lo_kph: float, hi_kph: float, need_kph: float, what: str, how: str, fix: str) -> None:
    """The speeds a verdict covers, in its notes; a warning where they stop short of ``need_kph``."""
    from ridecalc.analysis import coverage

    rep.notes.append(coverage.analysed(lo_kph, hi_kph, how))
    short = coverage.short_of(hi_kph, need_kph, what, fix)
    if short:
        rep.warnings.append(short)


def simulate(setup, duration_s: float | None = None, seed: int | None = None, seeds: int | None = None,
             roughness: float | None = None) -> Result:
    """Time-domain run of the setup's manoeuvre over its seed ensemble: the trace of the first
    road (``time_s``, ``frh_mm``, ...) as the columns, the verdict in ``summary`` (``ridecalc
    simulate``), against the logged ride heights (``extra["vs_log"]``) when the manoeuvre is a log.

        sim = ridecalc.simulate(s, seeds=3)
        sim.summary["porpoising"], sim.summary["onset_kph"]   # the verdict over 3 roads
        sim.time_s, sim.frh_mm                                 # the first road's trace [s, mm]
    """
    from ridecalc.analysis import runs
    from ridecalc.output import report

    s = with_road(_setup(setup), seed, roughness, seeds)
    outcome = runs.simulate([s], duration_s=duration_s)
    pitch = np.zeros(outcome.sim.t_s.size) if runs.is_quarter(s) else runs.rake_deg(outcome.sim, 0, s.wheelbase_m)
    sim = outcome.sim
    run, vs = _vs_log(s, lambda run: (run.v_m_s * 3.6, {
        a: np.interp(run.t_s, sim.t_s, sim[a][0] / 1e-3, left=np.nan, right=np.nan) for a in _axles(s)}),
        "time-domain")
    verdict = report.simulate_report(s.name, outcome)
    _cover(verdict, float(sim.speed_kph.min()), float(sim.speed_kph.max()), s.top_speed_kph,
           f"the {s.manoeuvre.type} manoeuvre", f"time domain, {s.manoeuvre.type}",
           "a ramp to the top speed: manoeuvre.to_kph, or no manoeuvre for the default ramp"
           if duration_s is None else "the run was cut short by --duration")
    if vs is not None:
        verdict.summary["vs_log"] = report.to_document(vs)
    trace = report.trace_report(s.name, outcome, pitch)
    return _result(verdict, "simulate", ("trace_plot", (s.name, outcome, pitch), {"log": run}), table=trace,
                   trace=trace, vs_log=vs, data=outcome)


def rule_of(setup, rule=None, what: str = "", **given):
    """The setup (its road replaced as the rule says, its default ramp reaching the rule's top speed
    plus margin) and the rule resolved for it: ``rule`` (a :class:`Rule` or None) with the keyword
    arguments given (None: not given) on top, validated once (:class:`ridecalc.input.rule.Rule`).
    ``what``: a half car's command (None for either kind); the lap-time objective needs a track."""
    from ridecalc.errors import InputError
    from ridecalc.physics import car as carmod

    if rule is not None and not isinstance(rule, Rule):
        raise InputError(f"rule={rule!r}: expected a ridecalc.Rule")
    r = Rule.build(rule, flags=given.pop("flags", False), **given)
    from ridecalc.analysis import verdict

    s = _setup(setup)
    if what:
        s = carmod.require_half(s, what)
    s = verdict.ready(s, r)
    r = r.of(s)
    if r.objective == "laptime" and (_is_quarter(s) or s.lap.track is None):
        raise InputError(f"{s.name}: objective laptime (--objective laptime) needs a track (lap.track.file in the "
                         "car or setup)")
    return s, r


def judge(setup, rule=None, base=None, **rule_fields):
    """Whether a setup holds the rule, as every command that decides asks it (a
    :class:`ridecalc.analysis.verdict.Verdict`: ``holds``, ``why``, ``onset_kph``, ``line()``):
    ``rule`` a :class:`Rule` (default: the setup's own, from its ``sweep:`` section) with any of its
    fields given as keywords on top; balance judged against ``base`` (default: the setup itself).

        v = ridecalc.judge(s, margin_kph=15)
        v.holds, v.why
    """
    from ridecalc.analysis import verdict

    s, r = rule_of(setup, rule, **rule_fields)
    return verdict.judge(s, r, base=None if base is None else _setup(base))


def risk(setup, samples: int = 1024, seed: int = 0, rule=None, **rule_fields) -> Result:
    """The probability that the car porpoises below its top speed + margin over its ``uncertainty:``
    section (``ridecalc risk``): ``samples`` scrambled Sobol points (seeded by ``seed``) through the
    batched linear stability; ``rule`` and its fields as keywords (``margin_kph=15``) say the speeds.
    Rows: every sample's key values and onset; summary: ``probability``, ``ci95``, ``quantiles_kph``
    and ``sobol`` ({key: {first, total}}); ``data``: the :class:`ridecalc.analysis.risk.RiskResult`.

        r = ridecalc.risk("configs/setup2_uncertain.yaml", samples=1024)
        r.summary["probability"], r.summary["ci95"], r.onset_kph
    """
    from ridecalc.analysis import risk as riskmod
    from ridecalc.errors import InputError
    from ridecalc.input.rule import MAX_SEED
    from ridecalc.output import report

    riskmod.check_samples(samples)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise InputError(f"--seed {seed}: expected a whole number >= 0 and <= {MAX_SEED}")
    s, r = rule_of(setup, rule, **rule_fields)
    res = riskmod.analyse(s, r, samples=int(samples), seed=int(seed))
    return _result(report.risk_report(res), "risk", ("risk_plot", (res,), {}), data=res)


def sweep(setup, front_mm=None, rear_mm=None, absolute: bool | None = None, time_domain: bool | None = None,
          ref_speeds_kph=None, top_speed_kph: float | None = None, decision_kph: float | None = None,
          balance_tolerance_pct: float | None = None, margin_kph: float | None = None,
          rh_tolerance_mm: float | None = None, objective: str | None = None, vary=None, samples: int | None = None,
          design: str = "lhs", design_seed: int = 0, seed: int | None = None, seeds: int | None = None,
          roughness: float | None = None, workers: int | None = None, scheduler: str | None = None,
          chunk_size: int = 1000, progress=None, min_clearance_mm: float | None = None, scenario: str | None = None,
          rule=None) -> Result:
    """Static ride-height sweep with its recommendation (``ridecalc sweep``); ``front_mm`` and
    ``rear_mm`` are (start, stop, step) offsets (or heights with ``absolute``), default the setup's.
    ``vary`` (a list of ``KEY=A:B:S`` or ``KEY=a,b,c``, or a dict ``{key: [a, b, c] | (lo, hi) |
    (lo, hi, step)}``) makes it a design study over any numeric keys (``samples``: a Latin-hypercube
    or random design; stepped and listed keys are sampled among their values); ``workers`` or ``scheduler`` run the
    points on a Dask cluster. ``progress(stage, fraction)`` is told how far it got.

        sw = ridecalc.sweep(s)                      # the setup's sweep: section
        sw.summary["recommended_frh_mm"], sw.summary["recommended_rrh_mm"]
        st = ridecalc.sweep(s, vary={"suspension.rear.spring_n_per_mm": (300, 700, 100)}, time_domain=False)
        st.to_pandas()[["suspension.rear.spring_n_per_mm", "onset_kph"]]

    The rule (``rule``, a :class:`ridecalc.Rule`, and the keywords of its fields on top of it:
    ``top_speed_kph``, ``margin_kph``, ...; None takes the setup's) is what every point is judged by.
    """
    from ridecalc.analysis import engines
    from ridecalc.analysis import ride_height_sweep as sweepmod
    from ridecalc.errors import InputError
    from ridecalc.output import report

    given = dict(top_speed_kph=top_speed_kph, margin_kph=margin_kph, rh_tolerance_mm=rh_tolerance_mm,
                 balance_tolerance_pct=balance_tolerance_pct, min_clearance_mm=min_clearance_mm,
                 decision_kph=decision_kph, ref_speeds_kph=ref_speeds_kph, objective=objective, time_domain=time_domain,
                 road_seed=seed, seeds=seeds, roughness=roughness)
    if _is_quarter(_setup(setup)):
        if vary or (objective or getattr(rule, "objective", "downforce")) != "downforce":
            raise InputError("sweep of a quarter car: its static height only, by downforce (no --vary, no lap time: a "
                             "quarter car has no lap)")
        s, r = rule_of(setup, rule, **given)
        return _quarter_sweep(s, front_mm, r, progress)
    s, r = rule_of(setup, rule, "sweep", **given)
    cfg = s.sweep
    common = dict(progress=progress, chunk_size=chunk_size)
    if vary:
        from ridecalc.analysis import study

        if front_mm is not None or rear_mm is not None or absolute:
            raise InputError("sweep: --vary replaces the static-height grid; give the heights as --vary keys "
                             "(static_ride_height_mm.front=...) instead of --front/--rear")
        if scenario is not None:
            raise InputError("sweep --vary --scenario: a study runs the setup as given; write the scenario's keys "
                             "into a setup of its own to study the car in it")
        factors = study.factors_from(vary)
        study.check_keys(s, factors, r.time_domain)
        points = study.design(factors, samples, design, design_seed)
        study.validate(s, factors, points)  # before a cluster starts

        def run(eng):
            return study.run(s, factors, points, r, engine=eng, validated=True, **common)
    else:
        if samples is not None:
            raise InputError("sweep: --samples needs --vary")
        grid = sweepmod.Grid(sweepmod.axis(cfg.front_mm if front_mm is None else front_mm, "front_mm"),
                             sweepmod.axis(cfg.rear_mm if rear_mm is None else rear_mm, "rear_mm"),
                             cfg.absolute if absolute is None else absolute)

        def run(eng):
            return sweepmod.run(s, grid, r, engine=eng, scenario=scenario, **common)
    eng = engines.engine(workers, scheduler)
    try:
        res = run(eng)
    finally:
        eng.close()
    picture = ("study_plot" if res.varied_keys else "sweep_plot", (res,), {})
    return _result(report.sweep_report(res), "sweep", picture, data=res)


def _quarter_sweep(s, heights_mm, rule, progress) -> Result:
    """A quarter car's sweep: its one static height over ``heights_mm`` (start, stop, step; default
    the base +-10 mm in 1 mm steps) under ``rule``."""
    from ridecalc.analysis import ride_height_sweep as sweepmod
    from ridecalc.output import report

    h0 = s.static_ride_height_mm
    spec = heights_mm if heights_mm is not None else (max(h0 - 10.0, 1.0), h0 + 10.0, 1.0)
    heights = sweepmod.axis(spec, "--front (a quarter car's static heights, mm)")
    res = sweepmod.quarter_run(s, heights, rule, progress=progress)
    return _result(report.quarter_sweep_report(res), "sweep", ("quarter_sweep_plot", (res,), {}), data=res)


def optimise_search(budget, seed) -> None:
    """An optimisation's budget and search seed checked before any work (the optimiser's own check)."""
    from ridecalc.analysis import optimiser

    optimiser.check_search(budget, seed)


def optimise(setup, vary, objective: str | None = None, budget: int = 2000, seed: int = 0,
             decision_kph: float | None = None, ref_speeds_kph=None, top_speed_kph: float | None = None,
             balance_tolerance_pct: float | None = None, margin_kph: float | None = None,
             rh_tolerance_mm: float | None = None, min_clearance_mm: float | None = None,
             time_domain: bool | None = None, road_seed: int | None = None, seeds: int | None = None,
             roughness: float | None = None, workers: int | None = None, scheduler: str | None = None,
             progress=None, rule=None) -> Result:
    """The best setup over many keys under the sweep's rule (``ridecalc optimise``): scipy's
    differential evolution, each generation one batch, stepped and listed keys as integers.

    ``vary``: ``{key: [a, b, c] | (lo, hi) | (lo, hi, step)}`` (a list is a catalogue) or strings
    ``"KEY=A:B:S"``; ``objective``: ``"downforce"`` (most at ``decision_kph``, default the last
    reference speed) or ``"laptime"`` (the setup's lap.track); ``budget``: about how many points
    the search evaluates; ``seed``: the search's (same seed, same answer). The rule's figures
    (``margin_kph``, ``balance_tolerance_pct``, ``rh_tolerance_mm``, ``min_clearance_mm``) are the
    sweep's. Rows: each key's base and best value; ``summary``: the figures, the history
    (``summary["history"]``), what binds; ``extra["setup"]`` the best setup (None if none held).

        r = ridecalc.optimise(s, vary={"static_ride_height_mm.front": (10, 30, 1),
                                       "suspension.rear.spring_n_per_mm": [400, 450, 500, 550]}, budget=400)
        r.summary["best"]["changes"]      # {"static_ride_height_mm.front": +6.0, ...}
    """
    from ridecalc.analysis import engines, optimiser, study
    from ridecalc.errors import InputError
    from ridecalc.output import report

    s, r = rule_of(setup, rule, "optimise", top_speed_kph=top_speed_kph, margin_kph=margin_kph,
                   rh_tolerance_mm=rh_tolerance_mm, balance_tolerance_pct=balance_tolerance_pct,
                   min_clearance_mm=min_clearance_mm, decision_kph=decision_kph, ref_speeds_kph=ref_speeds_kph,
                   objective=objective, time_domain=time_domain, road_seed=road_seed, seeds=seeds, roughness=roughness)
    factors = study.factors_from(vary)
    if not factors:
        raise InputError("optimise: give at least one key to vary (--vary KEY=LO:HI[:STEP] or KEY=a,b,c)")
    study.check_keys(s, factors, r.time_domain)
    eng = engines.engine(workers, scheduler)
    try:
        o = optimiser.optimise(s, factors, r, budget=budget, seed=seed, engine=eng, workers=workers or 1,
                               progress=progress)
    finally:
        eng.close()
    return _result(report.optimise_report(o), "optimise", ("optimise_plot", (o,), {}), data=o, setup=o.setup())


def calibrate(setup, fit=(), log=None, speed: str | None = None, frh: str | None = None, rrh: str | None = None,
              time: str | None = None, distance: str | None = None, porpoising: bool = False,
              progress=None, rule=None) -> Result:
    """Fit keys of the setup and the logger's offsets to a logged run (``ridecalc calibrate``):
    bounded least squares of the quasi-static ride heights at the log's steady samples.

    ``fit``: keys (``"aero.correlation.czs_scale"``, ``"suspension.rear.spring_n_per_mm=400:700"``,
    ``"log.frh_offset_mm"``); ``log``: a logger export (default: the setup's ``manoeuvre: {type:
    log}``) with its channel names ``speed``, ``frh``, ``rrh`` (and ``time`` or ``distance``). Rows:
    each key before and after with its 95 % interval [same unit as the key]; ``summary``: the
    values, intervals, correlation matrix, RMS before and after [mm]; ``extra["setup"]`` the
    calibrated setup. ``porpoising``: where the log porpoises, fit one or two keys (``fit``,
    default the decay exponent and the aero lag) so that the time domain driven by the log's speed
    porpoises from the logged onset [kph] at the logged frequency [Hz].

        r = ridecalc.calibrate(s, fit=["aero.correlation.czs_scale", "log.frh_offset_mm"])
        r.summary["values"], r.summary["ci95"], r.summary["rms_after_mm"]

    ``extra["verdict"]``: the calibrated car under ``rule`` (the setup's own by default), judged on
    its default ramp; ``extra["unfit"]`` (and ``summary["not_determined"]``): why the fit is not a
    setup to write (a key at an end of its range, undetermined, or none fitted), empty when it is.
    """
    from pydantic import ValidationError

    from ridecalc.analysis import calibration, logs
    from ridecalc.errors import InputError
    from ridecalc.input.config import Manoeuvre
    from ridecalc.output import report
    from ridecalc.physics import car as carmod

    s = carmod.require_half(_setup(setup), "calibrate")
    if fit is None:
        fit = []
    elif isinstance(fit, str):
        fit = [fit]
    elif isinstance(fit, dict):  # {key: None | (lo, hi)}
        fit = [k if v is None else f"{k}={v[0]}:{v[1]}" for k, v in fit.items()]
    elif not isinstance(fit, (list, tuple)):
        raise InputError(f"calibrate fit={fit!r}: expected keys ['KEY', 'KEY=LO:HI'] or {{key: (lo, hi)}}")
    if log is not None:
        if speed is None:
            raise InputError("calibrate --log: name the log's speed channel (--speed)")
        try:
            m = Manoeuvre.model_validate({"type": "log", "file": str(log), "speed": speed, "frh": frh, "rrh": rrh,
                                          "time": time, "distance": distance})
        except ValidationError as exc:
            raise InputError(f"--log {log}: {exc.errors()[0]['msg']}") from None
        s = s.model_copy(update={"manoeuvre": m})
    elif s.manoeuvre.type != "log":
        raise InputError(f"{s.name}: calibrate needs a log: the setup's manoeuvre: {{type: log, file, speed, frh, rrh}} "
                         "or --log FILE --speed CHANNEL --frh CHANNEL --rrh CHANNEL")
    elif frh is not None or rrh is not None or speed is not None:
        raise InputError("calibrate: --speed, --frh and --rrh name the channels of --log FILE")
    if porpoising:  # the log as the model sees it: offsets off (the detector reads oscillations)
        run = logs.load(s.manoeuvre)
        p = calibration.porpoising_fit(s, run, list(fit) or calibration.PORPOISING_KEYS, progress)
        v = _judged_on_ramp(p["setup"], rule)
        rep = report.with_verdict(report.porpoising_calibration_report(s, run, p), v, "the calibrated setup")
        return _result(rep, "calibrate", data=p, setup=p["setup"], verdict=v, unfit=[])
    raw = s.manoeuvre.model_copy(update={"frh_offset_mm": 0.0, "rrh_offset_mm": 0.0})
    run = logs.load(raw)
    c = calibration.calibrate(s, run, list(fit), progress)
    v = _judged_on_ramp(c.setup, rule)
    rep = report.with_verdict(report.calibration_report(c), v, "the calibrated setup")
    unfit = calibration.not_determined(c)
    if unfit:
        rep.notes.insert(1, "not a setup to write: " + "; ".join(unfit))
        rep.notes_first += 1
    rep.summary["not_determined"] = unfit
    return _result(rep, "calibrate", ("calibration_plot", (c,), {}), data=c, setup=c.setup, verdict=v, unfit=unfit)


def _judged_on_ramp(s, rule):
    """A calibrated car's verdict on its default ramp (a log's speed trace seldom reaches the top
    speed plus the margin that the rule needs)."""
    from ridecalc.analysis import verdict
    from ridecalc.input.config import MAX_KPH, default_manoeuvre

    _, r = rule_of(s, rule)
    on_ramp = s.model_copy(update={"manoeuvre": default_manoeuvre(min(r.clear_kph, MAX_KPH))})
    return verdict.judge(on_ramp, r)


def report(setup, track=None, time_domain: bool = True, progress=None, files=()) -> Result:
    """A debrief of the setup in one self-contained HTML page (``ridecalc report``): its inputs,
    the quasi-static table, the stability modes, the time-domain verdict, the sweep with its pick
    and the lap, each with its picture inline as SVG. ``extra["html"]`` is the page; the rows are
    the sections and what each says first. ``files``: the setup's own files (its YAML and car
    chain), listed with the maps it names.

        page = ridecalc.report(s).extra["html"]
    """
    import hashlib

    from ridecalc.install import VERSION as __version__
    from ridecalc.input.config import input_paths
    from ridecalc.output import debrief
    from ridecalc.output.report import Report

    s = _setup(setup)
    tick = progress or (lambda stage, frac: None)
    half = not _is_quarter(s)
    sections, rows = [], []

    def part(title, result, caption, first=None, columns=None):
        sections.append((title, debrief.table(result.report, columns) + debrief.notes(result.notes) +
                         debrief.figure(result, caption)))
        rows.append([title, first if first is not None else (result.notes[0] if result.notes else "")])

    tick("solve", 0.05)
    part("Quasi-static: ride heights, loads, balance, efficiency", solve(s), "ride heights and loads against speed")
    tick("stability", 0.15)
    st = stability(s)
    part("Stability: modes against speed", st, "frequency and damping of each mode against speed")
    given = [f"the setup as given: {st.notes[0]}" if st.notes else ""]
    if time_domain:
        tick("time domain", 0.25)
        sim = simulate(s)
        sections.append(("Time domain", debrief.table(sim.report) + debrief.notes(sim.report.notes)
                         + debrief.figure(sim, "the run's ride heights" + ("" if not half else ", pitch")
                                          + " and acceleration, every road")))
        rows.append(["Time domain", sim.report.notes[0] if sim.report.notes else ""])
        if sim.report.notes:
            given.append(f"  in the time domain: {sim.report.notes[0]}")
    tick("verdict", 0.35)
    given.insert(0, f"verdict: the setup {judge(s, time_domain=time_domain).line()}")
    tick("sweep", 0.4)
    sw = sweep(s, time_domain=time_domain)
    first = sw.report.notes_first
    answer = [line for line in sw.report.notes[:first] if "\n" not in line][:8]
    sections.append(("Static ride-height sweep", debrief.notes(sw.report.notes[:first]) +
                     debrief.table(sw.report) + debrief.notes(sw.report.notes[first:])
                     + debrief.figure(sw, "the sweep: onset and downforce, the pick")))
    rows.append(["Sweep", answer[0] if answer else ""])
    answer = [g for g in given if g] + answer
    if half:
        if s.lap.track is not None or track is not None:
            tick("lap", 0.8)
            lp = lap(s, track=track, time_domain=time_domain)
            part("Lap", lp, "speed, ride heights and acceleration along the lap", columns=None)
    if not answer:
        answer = [f"{rows[1][0]}: {rows[1][1]}"] if len(rows) > 1 else []
    paths = list(dict.fromkeys([str(f) for f in files] + input_paths(s)))
    inputs = []
    for f in paths:
        try:
            inputs.append((f, hashlib.sha256(Path(f).read_bytes()).hexdigest()[:16]))
        except OSError:
            inputs.append((f, "(not readable)"))
    from ridecalc.output import mapreport

    check, _ = mapreport.check_report(s)
    sections.append(("Resolved configuration", "<details open><summary>every key as the run used it</summary>"
                     + debrief.table(check) + "</details>"))
    tick("page", 0.95)
    page = debrief.document(s, sections, inputs, answer, __version__)
    rep = Report(f"{s.name}: debrief", ["section", "says"], rows, [f"{len(sections)} sections, {len(page)} bytes"],
                 {"setup": s.name, "sections": [t for t, _ in sections], "bytes": len(page)})
    return _result(rep, "report", data=page, html=page)


def half_car(setup, command: str):
    """The setup if it is a half car; else an InputError naming the command and why it needs one."""
    from ridecalc.physics import car as carmod

    return carmod.require_half(_setup(setup), command)


def sweep_size(setup, front_mm=None, rear_mm=None, vary=None, samples: int | None = None,
               time_domain: bool = True) -> int:
    """How many points a sweep (or a study with ``vary``) will run, its keys checked first: what
    a progress bar says before a cluster is announced (the sweep checks everything again)."""
    import math

    from ridecalc.analysis import ride_height_sweep as sweepmod
    from ridecalc.analysis import study

    s = _setup(setup)
    if vary:
        factors = study.factors_from(vary)
        study.check_keys(s, factors, time_domain)
        return int(samples) if samples is not None else math.prod(len(f.values) for f in factors)
    cfg = s.sweep
    return (sweepmod.axis(front_mm or cfg.front_mm, "--front" if front_mm else "sweep.front_mm").size *
            sweepmod.axis(rear_mm or cfg.rear_mm, "--rear" if rear_mm else "sweep.rear_mm").size)


def cluster(workers: int | None = None, scheduler: str | None = None) -> str | None:
    """Where the points will run, checked before any work (dask there, the numbers sane): a line to
    say, or None for this process."""
    if workers is None and scheduler is None:
        return None
    from ridecalc.analysis import engines

    engines.check(workers, scheduler)
    return "running the points on " + (f"a local dask cluster of {workers} workers" if workers is not None
                                       else f"the dask scheduler {scheduler}")


def check(setup) -> Result:
    """The resolved configuration the run will use, key by key, and what follows from it at rest
    (``ridecalc check``); ``extra["warnings"]``: what the maps miss.

        ridecalc.check(s)["value"]
    """
    from ridecalc.output import mapreport

    rep, warnings = mapreport.check_report(_setup(setup))
    return _result(rep, "check", warnings=warnings)


def map_info(source, points=(), fit: str | None = None, kernel: str | None = None, smoothing: float | None = None,
             columns: dict | None = None, ride_height_unit: str = "mm", export: bool = False) -> Result:
    """What an aero map holds (``ridecalc map``): a map file (a grid, a tidy file, an ``.aer``, a run
    list with ``columns`` {frh, rrh, NAME: column}, a floor map) or a setup's maps (a setup, or a
    path ending .yaml): domain, missing cells, fit residuals, held-out errors, values at
    ``points`` ((FRH, RRH) mm; a floor map: (RH,)). ``fit``/``kernel``/``smoothing`` replace the
    setup's fit; ``export``: a setup's fitted maps on a 1 mm grid in ``extra["grid"]``.

        ridecalc.map_info(s, points=[(10, 30)]).to_rows()
    """
    from ridecalc.analysis import mapinfo
    from ridecalc.errors import InputError
    from ridecalc.input.mapfile import is_floor_map
    from ridecalc.output import mapreport
    from ridecalc.physics import aero

    if fit is not None and fit not in aero.FITS:
        raise InputError(f"--fit {fit!r}: expected {', '.join(aero.FITS)}")
    if (kernel is not None or smoothing is not None) and fit not in (None, "rbf"):
        raise InputError(f"--kernel and --smoothing belong to --fit rbf, not --fit {fit}")
    if kernel is not None and kernel not in aero.RBF_KERNELS:
        raise InputError(f"--kernel {kernel!r}: expected {', '.join(aero.RBF_KERNELS)}")
    if smoothing is not None and not 0 <= smoothing <= 1000:
        raise InputError(f"--smoothing {smoothing:g}: expected 0 to 1000")
    given = {"fit": fit or ("rbf" if kernel is not None or smoothing is not None else None), "kernel": kernel,
             "smoothing": smoothing}
    override = {k: v for k, v in given.items() if v is not None}
    is_setup = not isinstance(source, (str, Path)) or str(source).lower().endswith((".yaml", ".yml"))
    grid = None
    if is_setup:
        s = mapinfo.with_fit(_setup(source), override)
        if export:
            grid = mapreport.export_grid(s)
        if _is_quarter(s):
            floor = s.aero.floor.file
            rep = mapreport.floor_report(floor, points)
            from ridecalc.input.mapfile import read_floor_map

            picture = ("floor_plot", (s.name, *read_floor_map(floor)), {"static_mm": s.static_ride_height_mm})
        else:
            fits = mapinfo.fitted_setup(s)
            rep = mapreport.maps_report(f"{s.name}: aero maps (absolute values)", fits, mapinfo.aero_points(points),
                                        {"setup": s.name})
            sr = s.static_ride_height_mm
            picture = ("map_plot", (s.name, fits), {"static_mm": (sr.front, sr.rear)})
        return _result(rep, "map", picture, grid=grid, data=s)
    if export:
        raise InputError("--export takes a setup (its fitted maps), not a map file")
    if columns is None and not str(source).lower().endswith(".aer") and is_floor_map(source):
        from ridecalc.input.mapfile import read_floor_map

        rep = mapreport.floor_report(source, points)
        return _result(rep, "map", ("floor_plot", (str(source), *read_floor_map(source)), {"static_mm": None}))
    try:
        fits = mapinfo.fitted_file(source, mapinfo.file_fit(override), columns, ride_height_unit)
    except InputError as exc:
        if columns is None and ":1:" in str(exc) and "expected a number" in str(exc):
            raise InputError(f"{exc}; if it is a run list (a CFD or rig export, one run per row), name its "
                             "columns: --columns frh=COL,rrh=COL,NAME=COL [--ride-height-unit m]") from None
        raise
    rep = mapreport.maps_report(f"{source}: aero map", fits, mapinfo.aero_points(points), {"file": str(source)})
    return _result(rep, "map", ("map_plot", (str(source), fits), {"static_mm": None}))


def is_quarter(setup) -> bool:
    """Whether the setup is a quarter car (``model: quarter_car``)."""
    from ridecalc.analysis import runs

    return runs.is_quarter(_setup(setup))


_is_quarter = is_quarter


def lap(setup, track=None, time_domain: bool = True, seed: int | None = None, seeds: int | None = None,
        roughness: float | None = None, accel_scale_g: float | None = None) -> Result:
    """Lap time on a track (default the setup's ``lap.track``): the trace vs distance
    (``distance_m``, ``speed_kph``, ``downforce_n``, ...) as the columns, lap and sector times and
    porpoising's cost in ``summary`` (``ridecalc lap``).

        lp = ridecalc.lap(s)
        lp.summary["lap_time_s"], lp.summary["time_lost_in_time_domain_s"]   # [s]
    """
    from ridecalc.analysis import lap_time
    from ridecalc.output import report
    from ridecalc.physics import car as carmod

    s = with_road(carmod.require_half(_setup(setup), "lap"), seed, roughness, seeds)
    o = lap_time.lap_of(s, lap_time.track_of(s, track), time_domain=time_domain)
    trace = report.lap_trace_report(o)
    rep = report.lap_report(o)
    _lap_speed_cover(rep, s)
    return _result(rep, "lap", ("lap_plot", (o,), {"accel_scale_g": accel_scale_g}), table=trace,
                   trace=trace, data=o)


def _lap_speed_cover(rep, s) -> None:
    """The car's verdicts are judged up to its declared top speed (the default ramp and the sweep
    with their margin over it): a lap faster than that is said, and past the margin warned."""
    margin = s.sweep.margin_kph
    fastest = float(rep.summary.get("top_speed_kph", np.nan))
    if not fastest > s.top_speed_kph + 0.5:
        return
    text = (f"the lap reaches {fastest:.1f} kph, faster than the setup's top_speed_kph {s.top_speed_kph:g}, to which "
            "stability judges the car")
    reach = s.top_speed_kph + margin
    ramp = "the default ramp and " if "manoeuvre" not in s.model_fields_set else ""  # a ramp of its own: its own reach
    if fastest > reach:
        rep.warnings.append(f"{text}, and past {ramp}the sweep's margin of {margin:g} kph (to {reach:g} "
                            "kph): set top_speed_kph to what the car reaches")
    else:
        rep.notes.append(f"{text}; {ramp}the sweep's margin reach{'' if ramp else 'es'} {reach:g} kph")


def fail_if_conditions(conditions, setups: int = 2) -> list[str]:
    """``--fail-if`` conditions parsed (bad usage before any work): each ``WHICH.NAME OP NUMBER``
    with WHICH one of the ``setups`` compared."""
    from ridecalc.analysis import comparison as comparemod
    from ridecalc.errors import InputError

    if setups > comparemod.MAX_SETUPS:
        raise InputError(f"compare: at most {comparemod.MAX_SETUPS} setups (found {setups})")
    conditions = [conditions] if isinstance(conditions, str) else list(conditions)
    for c in conditions:
        comparemod.parse_condition(c)
    return conditions


def compare(a, b, *more, speeds_kph=None, time_domain: bool = True, rule=None, margin_kph: float | None = None,
            fail_if=()) -> Result:
    """Figures of two or more setups side by side with their deltas against the first (``ridecalc
    compare``), and which of their inputs differ (``summary["differs"]``).

        c = ridecalc.compare(a, b, speeds_kph=[150, 250])
        c.to_pandas().set_index("figure").loc["downforce_250kph_n"]   # a, b and delta_b [N]

    Each setup is analysed to its top speed plus the rule's margin and judged by the rule
    (``rule``, ``margin_kph`` on top; the setup's ``sweep:`` section by default): ``holds_rule``.
    ``fail_if``: conditions (``"b.stability_onset_kph < 300"``) checked before any work (a figure
    the comparison will not have is an error) and after it: those that hold in ``extra["held"]``.
    """
    from ridecalc.analysis import comparison as comparemod
    from ridecalc.output import report

    rule = Rule.build(rule, margin_kph=margin_kph)
    setups = [_setup(x) for x in (a, b, *more)]
    conditions = fail_if_conditions(fail_if, len(setups))
    sa = setups[0]
    sp = (sorted(set(list(sa.sweep.reference_speeds_kph) + [sa.top_speed_kph])) if speeds_kph is None
          else [float(v) for v in speeds_kph])
    comparemod.check_conditions(conditions, _is_quarter(sa), sp, time_domain,
                                all(comparemod.has_lap(s) for s in setups), len(setups))
    cmp = comparemod.compare(*setups[:2], sp, time_domain, *setups[2:], rule=rule)
    held = comparemod.failing(cmp, conditions)
    return _result(report.compare_report(cmp), "compare", data=cmp, held=held)


def target(setup, at_kph: float, frh_mm: float | None = None, rrh_mm: float | None = None,
           balance_pct: float | None = None, by=(), scenario: str | None = None, rule=None) -> Result:
    """The static heights (and ``by`` keys) that give the dynamic FRH and RRH [mm] and front balance
    [%] asked at ``at_kph`` (``ridecalc target``): a row per unknown (before, after, change); the
    new setup in ``extra["setup"]``; the figures at that speed and top speed in ``summary``.

        r = ridecalc.target(s, at_kph=250, frh_mm=8, rrh_mm=30)
        r.summary["changes"]   # {"static_ride_height_mm.front": +3.2, ...}
        r.summary["verdict"]["holds"]   # the new setup, rounded to the crew's steps, under the rule

    ``extra["setup"]`` has the keys rounded to the car's adjuster steps (``adjusters.steps``, or a
    default per kind of key) and ``extra["verdict"]`` is that setup's under ``rule`` (the setup's own
    by default: its ``sweep:`` section).
    """
    from ridecalc.analysis import adjust, targets, verdict
    from ridecalc.output import report
    from ridecalc.physics import car as carmod

    s = carmod.require_half(_setup(setup), "target")
    _, r = rule_of(s, rule, "target")
    t = targets.solve_target(s, float(at_kph), frh_mm, rrh_mm, balance_pct, list(by), scenario=scenario)
    new, steps = adjust.rounded(t.setup, t.keys)
    # its balance against the setup's, unless the target moves the balance on purpose (then its own)
    v = verdict.judge(new, r, base=None if balance_pct is not None else s)
    rep = report.with_verdict(report.target_report(t, steps), v)
    for w in new.aero.wings:
        moved = getattr(w, "alpha_deg", None)
        if moved is not None and abs(moved) > WING_REACH_DEG:
            rep.warnings.append(f"{w.name}: {moved:+.1f} deg from the maps' angle: Eq. 3 is a fit near it and knows "
                                f"no stall; beyond +-{WING_REACH_DEG:g} deg check the wing's own data")
    return _result(rep, "target", data=t, setup=new, verdict=v)


WING_REACH_DEG = 10.0  # a wing's angle change beyond which a target warns that Eq. 3 is stretched


def scenario(setup, name: str) -> Setup:
    """The setup in one of its ``scenarios:`` (``--scenario NAME``): its keys set, the static heights
    moved by the scenario's changes, validated like a file.

        full = ridecalc.scenario(s, "full_fuel")
        ridecalc.solve(full).frh_mm
    """
    from ridecalc.analysis import scenarios

    return scenarios.apply(_setup(setup), name)
