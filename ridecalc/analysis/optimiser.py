"""The best setup over many keys at once: scipy's differential evolution under the sweep's rule.

The search: each generation is one batch through the batched kernels (``vectorized=True``): the
quasi-static solve at the reference speeds (downforce at the decision speed, balance against the
base's at every reference speed, the lowest ride height) and the linear stability from 0 kph to
past the top speed plus the margin (flutter onset and static divergence). The rule enters as
constraints, handled by scipy's feasibility rules (a feasible point beats an infeasible one; two
infeasible points compare by how far they miss), never as NaN:

- margin: the onset (the earlier of flutter and divergence; none found counts as the highest
  speed analysed) at least ``margin_kph`` over the top speed;
- balance: within ``tolerance_pct`` of the base's at every reference speed;
- clearance: the lowest quasi-static ride height above ``min_clearance_mm`` (no plank contact);
- a quasi-static solve that converges at every reference speed.

A stepped key (``START:STOP:STEP``) or a listed one (a catalogue) is an integer index into its
values (``integrality``), so only values that can be bought are evaluated; ``LO:HI`` is
continuous. Points already evaluated are not evaluated again (the search revisits them often).
When every key is stepped or listed and the whole space (the product of their value counts, and
the base) fits in the budget, there is nothing to search for: every point is evaluated, as one
batch, and ranked the same way; the report says the whole space was searched.

Then the final checks, as the sweep makes them: the best feasible points found (and the base)
through :func:`ridecalc.analysis.study.run`: the time domain on the setup's road, and on the
candidates, best first, the +-tolerance neighbours, the scenarios and the road seeds, until one
holds. That one is the pick.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ridecalc.analysis import aeromaps, runs, study
from ridecalc.analysis import ride_height_sweep as sweepmod
from ridecalc.analysis.engines import InProcess, run_chunks
from ridecalc.analysis.wording import sides
from ridecalc.errors import InputError
from ridecalc.input import keys as keymod

FINALISTS = 12          # best feasible points of the search taken to the final checks
# keys of the analysis, the road or the run, not of the car: the rule is judged with them
NOT_THE_CAR = ("top_speed_kph", "speeds_kph", "road", "sweep", "porpoising", "manoeuvre", "lap", "conditions",
               "scenarios", "adjusters", "plank.contact_stiffness_n_per_mm", "plank.contact_damping_n_s_per_mm")
CONSTRAINTS = ("margin", "balance", "clearance", "solve")
# the search's figures of a point, by name: a row of a (P, len(FIGURES)) array, read through COL
FIGURES = ("downforce_n", "onset_kph", "balance_shift_pct", "lowest_mm", "solved", "lap_time_s")
COL = {name: i for i, name in enumerate(FIGURES)}
DF, ONSET, SHIFT, LOW, SOLVED, LAP = (COL[n] for n in FIGURES)
MIN_BUDGET = 20
MAX_BUDGET = 100_000


@dataclass
class Generation:
    evaluations: int          # model evaluations so far (distinct points)
    best: float               # best feasible objective so far (N of downforce, or s of lap), NaN if none
    feasible_share: float     # of this generation's points


@dataclass
class OptimiseResult:
    base: object
    factors: list
    objective: str
    final: sweepmod.SweepResult      # the finalists; point 0 is the base
    history: list[Generation]
    evaluations: int                 # distinct points evaluated in the search
    proposed: int                    # points the optimiser proposed (repeats included)
    seed: int
    message: str                     # scipy's reason for stopping
    binding: list = field(default_factory=list)  # (constraint, key, value tried, what it gave)
    budget: int = 0
    screened: tuple = (0, 0)         # feasible points screened for the final checks, and how many held
    space: int = 0                   # the points of the whole space, when it was searched whole (else 0)

    @property
    def best(self) -> int:
        """Index of the pick in ``final`` (-1: no finalist held)."""
        return self.final.best

    @property
    def keys(self) -> list[str]:
        return [f.key for f in self.factors]

    def values(self, i: int) -> np.ndarray:
        return self.final.varied[i]

    def changed(self, i: int | None = None) -> list[str]:
        """The keys whose value at the pick (or at point ``i`` of ``final``) differs from the base's."""
        i = self.best if i is None else i
        if i < 0:
            return []
        return [k for k, a, b in zip(self.keys, self.values(0), self.values(i)) if a != b]

    @property
    def shown(self) -> int:
        """The pick, or without one the best-scoring finalist (what ``--write-failing`` writes; -1:
        no finalist beyond the base)."""
        if self.best >= 0:
            return self.best
        res = self.final
        if res.frh_mm.size < 2:
            return -1
        score = -res.lap_time_s if res.lap_time_s is not None else res.downforce_n[:, res.ref_kph.index(
            res.decision_kph)]
        score = np.where(np.isfinite(score), score, -np.inf)
        return int(1 + np.argmax(score[1:]))

    @property
    def verdict(self):
        """The verdict of the pick (or of the best finalist when none held; None without finalists)."""
        from ridecalc.analysis import verdict

        i = self.shown
        return None if i < 0 else verdict.of_point(self.final, i, f"{self.base.name}, optimised")

    def setup(self, failing: bool = False):
        """The pick as a setup (None without one; ``failing``: the best finalist when none held)."""
        i = self.best if not failing else self.shown
        if i < 0:
            return None
        return study.point_setup(self.base, self.keys, self.values(i), f"{self.base.name}, optimised")


class _Variables:
    """The optimiser's coordinates: an index into a key's values (stepped, listed) or the value,
    a continuous one on the crew's step of its key (:mod:`ridecalc.analysis.adjust`): every point
    the search evaluates is one a crew can set, so the point judged is the point written."""

    def __init__(self, factors: list[study.Factor], base=None):
        from ridecalc.analysis import adjust

        self.factors = factors
        self.steps = [adjust.step_of(base, f.key) if base is not None and f.continuous else np.nan for f in factors]
        self.values = [np.unique(np.asarray(f.values, float)) for f in factors]  # sorted, each value once
        for f, v in zip(factors, self.values):
            if not f.continuous and v.size < 2:
                raise InputError(f"--vary {f.key}: one distinct value; set it in the setup instead")
        self.integral = np.array([not f.continuous for f in factors])
        self.bounds = [(f.low, f.high) if f.continuous else (0, v.size - 1) for f, v in zip(factors, self.values)]

    def decode(self, x: np.ndarray) -> np.ndarray:
        """(S, N) coordinates -> (S, N) values."""
        from ridecalc.analysis import adjust

        out = np.array(x, float, copy=True)
        for j, f in enumerate(self.factors):
            if not f.continuous:
                idx = np.clip(np.rint(x[:, j]).astype(int), 0, self.values[j].size - 1)
                out[:, j] = self.values[j][idx]
            elif np.isfinite(self.steps[j]):  # on the crew's step, within the range
                v = adjust.to_step(out[:, j], self.steps[j])
                out[:, j] = np.where(v < f.low, f.low, np.where(v > f.high, f.high, v))
        return out

    def encode(self, values: np.ndarray) -> np.ndarray:
        """Values -> coordinates (a value off the catalogue: the nearest one's index)."""
        x = np.array(values, float, copy=True)
        for j, f in enumerate(self.factors):
            if f.continuous:
                x[j] = np.clip(x[j], f.low, f.high)
            else:
                x[j] = float(np.argmin(np.abs(self.values[j] - values[j])))
        return x

    def step(self, j: int) -> float:
        """One step of key j for the neighbours of the pick (a continuous key: 2 % of its range)."""
        f = self.factors[j]
        return 0.02 * (f.high - f.low) if f.continuous else 1.0


def check_ends(base, factors: list[study.Factor]) -> None:
    """Before any work: each key is the car's, and the car takes each of its range's ends and
    catalogue values (in every scenario), the other keys at the base's; a whole-number key has
    whole values. An error names the key and the value."""
    from ridecalc.analysis import scenarios

    data = base.model_dump()
    for f in factors:
        if any(f.key == k or f.key.startswith(k + ".") for k in NOT_THE_CAR):
            raise InputError(f"--vary {f.key}: not a setting of the car (the rule is judged with it); set it in the "
                             "setup or with the command's options")
        if isinstance(keymod.get(data, f.key), int) and (f.continuous or any(not float(v).is_integer()
                                                                             for v in f.values)):
            raise InputError(f"--vary {f.key}: a whole-number key; give whole values (START:STOP:STEP with a whole "
                             "step, or a list)")
        values = (f.low, f.high) if f.continuous else tuple(dict.fromkeys(f.values))
        for v in values:
            where = f"--vary {f.key}={v:g}:"
            try:
                s = study.point_setup(base, [f.key], [v], base.name, said="--vary")
                scenarios.all_of(s)
            except InputError as exc:
                said = str(exc).split(": ", 1)[-1]
                raise InputError(f"{where} the car cannot take it: {said}") from None


def violations(fig: np.ndarray, rule, reach_kph: float) -> np.ndarray:
    """(S, 4) how far each point of the search's figures misses each constraint of ``rule`` (0:
    met): the margin (no onset found counts as ``reach_kph``, the last speed analysed), the
    balance, the clearance and a solve with an equilibrium at every reference speed."""
    clear_kph, tol_pct, clearance_mm = rule.clear_kph, rule.balance_tolerance_pct, rule.min_clearance_mm
    good = fig[:, SOLVED] > 0
    onset = np.nan_to_num(fig[:, ONSET], nan=reach_kph)
    low = np.where(np.isneginf(fig[:, LOW]), clearance_mm - 10.0, fig[:, LOW])
    g = np.column_stack([clear_kph - onset, fig[:, SHIFT] - tol_pct, clearance_mm - low, np.zeros(len(fig))])
    g = np.where(good[:, None], np.maximum(g, 0.0), 0.0)
    g[~good, 3] = 1.0
    g[np.abs(g) < 1e-9] = 0.0
    return g


def search_chunk(setups, speeds, maps, base_bal, feasible_only: bool, rule) -> np.ndarray:
    """The search's figures of a chunk of points under ``rule``, (P, len(FIGURES)): downforce at the decision speed [N],
    onset [kph] (NaN: none up to the last speed), max |balance shift| [%-points] and lowest ride
    height [mm] (-inf: plank contact) of the point and of its +-tolerance neighbours and scenarios
    (quasi-statically: cheap, and what the final checks would otherwise rule out), 1 where every
    one of them has an equilibrium at every reference speed, else 0, and the lap time [s] (NaN
    unless computed). A pure function of its arguments: any engine gives the same."""
    ref, k_decision, laptime = rule.speeds_kph, rule.decision_index, rule.objective == "laptime"
    built, invalid = [], []  # each point and what it must hold with (its neighbours and scenarios)
    for i in range(len(setups)):
        try:  # a combination of values the car cannot take (each key's own ends were checked) is infeasible
            s = setups[i]
            _, hood, scen = sweepmod.neighbours(s, rule)
            built.append((s, hood + scen))
        except InputError:
            built.append(None)
            invalid.append(i)
    stand_in = next((b for b in built if b is not None), None) or (setups.base, [])
    built = [stand_in if b is None else b for b in built]
    setups = [b[0] for b in built]
    groups = [b[1] for b in built]
    sizes = np.array([1 + len(g) for g in groups])
    allof = [x for c, g in zip(setups, groups) for x in [c] + g]
    _, qsres = runs.solve(allof, ref, maps)
    own = np.concatenate([[0], np.cumsum(sizes)[:-1]])

    def worst(values, fn):
        return fn.reduceat(values, own)

    good = worst(runs.usable(qsres).all(axis=1).astype(int), np.minimum) > 0
    good[invalid] = False
    fz = (qsres["aero_f"] + qsres["aero_r"])[own, k_decision]
    shift = worst(np.abs(100 * qsres.balance_front - base_bal[None, :]).max(axis=1), np.maximum)
    low = np.minimum(qsres["frh"].min(axis=1), qsres["rrh"].min(axis=1)) / 1e-3
    low = worst(np.where(qsres.plank_contact.any(axis=1), -np.inf, low), np.minimum)
    st, _ = runs.stability_of(setups, speeds, maps, bottoming_ends=True)
    onset = np.fmin(st.onset_kph, st.divergence_kph)
    fig = np.column_stack([np.where(good, fz, np.nan), onset, np.where(good, shift, np.nan),
                           np.where(good, low, np.nan), good.astype(float), np.full(len(setups), np.nan)])
    if laptime:  # the lap of the points the constraints let through (or of every one that solves)
        ok = ~(violations(fig, rule, float(speeds[-1])) > 0).any(axis=1)
        pick = np.flatnonzero(ok if feasible_only else good)
        if pick.size:
            fig[pick, LAP] = sweepmod._lap_times([setups[i] for i in pick], maps)
    return fig


class Search:
    """The objective and the constraints of one optimisation, on one store of evaluated points."""

    def __init__(self, base, factors, rule, *, speeds, maps, base_bal, engine, workers: int, progress, budget: int):
        self.base, self.vars = base, _Variables(factors, base)
        self.keys = [f.key for f in factors]
        self.speeds, self.maps = speeds, maps
        self.objective, self.rule = rule.objective, rule
        self.base_bal, self.engine, self.workers = base_bal, engine, max(1, workers)
        self.tick, self.budget = progress or (lambda stage, frac: None), budget
        self.store: dict[bytes, np.ndarray] = {}   # values -> figures (a row of FIGURES)
        self.history: list[Generation] = []
        self.proposed = 0
        self.best_seen = np.nan
        self.scale = 1.0
        self.members, self.last_share = 0, 0.0

    # figures ----------------------------------------------------------------------------------
    def figures(self, values: np.ndarray, feasible_only: bool = True, count: bool = True) -> np.ndarray:
        """(S, len(FIGURES)) figures of the points, evaluating those not seen before in one batch."""
        keys = [np.ascontiguousarray(v, float).tobytes() for v in values]
        todo = [k for k in dict.fromkeys(keys) if k not in self.store]
        if todo:
            pts = np.array([np.frombuffer(k) for k in todo])
            setups = study.PointSetups(self.base, self.keys, pts)
            size = max(1, -(-len(todo) // self.workers))
            parts = run_chunks(self.engine, search_chunk, setups, size,
                               (self.speeds, self.maps, self.base_bal, feasible_only, self.rule))
            for k, row in zip(todo, np.concatenate(parts)):
                self.store[k] = row
        if count:
            self.proposed += len(keys)
        return np.array([self.store[k] for k in keys]).reshape(len(keys), len(FIGURES))

    def violations(self, fig: np.ndarray) -> np.ndarray:
        """(S, 4) how far each point misses each constraint (0: met)."""
        return violations(fig, self.rule, float(self.speeds[-1]))

    def energy_of(self, fig: np.ndarray) -> np.ndarray:
        """What the optimiser minimises: -downforce or the lap time, scaled by the base's."""
        e = fig[:, LAP] if self.objective == "laptime" else -fig[:, DF]
        return np.where(np.isfinite(e), e / self.scale, np.inf)

    def objective_of(self, fig: np.ndarray) -> np.ndarray:
        return fig[:, LAP] if self.objective == "laptime" else fig[:, DF]

    # what scipy calls ---------------------------------------------------------------------------
    def constraint(self, x: np.ndarray) -> np.ndarray:
        """(N, S) coordinates -> (4, S) violations; one generation's batch."""
        x = np.atleast_2d(np.asarray(x, float).T) if np.ndim(x) == 1 else np.asarray(x, float).T
        fig = self.figures(self.vars.decode(x))
        g = self.violations(fig)
        feas = ~(g > 0).any(axis=1)
        if feas.any():
            obj = self.objective_of(fig[feas])
            obj = obj[np.isfinite(obj)]
            if obj.size:
                b = obj.min() if self.objective == "laptime" else obj.max()
                better = b < self.best_seen if self.objective == "laptime" else b > self.best_seen
                if not np.isfinite(self.best_seen) or better:
                    self.best_seen = float(b)
        if feas.size == self.members:  # a generation's trials (not scipy's look at its best point)
            self.last_share = float(feas.mean())
        if not self.history and feas.size == self.members:  # the initial population: generation 0
            self.history.append(Generation(len(self.store), self.best_seen, self.last_share))
        n = len(self.store)
        self.tick(f"evaluations {n}/{self.budget}", 0.7 * min(1.0, self.proposed / self.budget))
        return g.T

    def generation(self, intermediate_result=None) -> bool:
        """scipy's callback after each generation: its figures into the history; True (stop) once
        the distinct points evaluated reach the budget."""
        self.history.append(Generation(len(self.store), self.best_seen, self.last_share))
        return len(self.store) >= self.budget

    def energy(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, float)
        x = x[:, None] if x.ndim == 1 else x
        return self.energy_of(self.figures(self.vars.decode(x.T), count=False))

    def nearest(self, n: int) -> np.ndarray:
        """The ``n`` points evaluated that miss the constraints least (each constraint's miss over
        the largest among the points), best objective first among equals (values, (n, N))."""
        if not self.store:
            return np.zeros((0, len(self.keys)))
        keys = list(self.store)
        fig = np.array([self.store[k] for k in keys])
        g = self.violations(fig)
        miss = (g / np.maximum(g.max(axis=0), 1e-12)).sum(axis=1)
        order = np.lexsort((self.energy_of(fig), miss))[:n]
        return np.array([np.frombuffer(keys[i]) for i in order]).reshape(-1, len(self.keys))

    def ranked(self) -> np.ndarray:
        """The distinct feasible points evaluated, best first (values, (P, N))."""
        if not self.store:
            return np.zeros((0, len(self.keys)))
        keys = list(self.store)
        fig = np.array([self.store[k] for k in keys])
        ok = ~(self.violations(fig) > 0).any(axis=1) & np.isfinite(self.energy_of(fig))
        idx = np.flatnonzero(ok)
        idx = idx[np.argsort(self.energy_of(fig[idx]), kind="stable")]
        return np.array([np.frombuffer(keys[i]) for i in idx]).reshape(-1, len(self.keys))


def check_search(budget, seed) -> None:
    """The search's budget (a whole number of evaluations, MIN_BUDGET to MAX_BUDGET) and seed (a
    whole number from 0 to 2^32 - 1), or an InputError naming the option."""
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or not MIN_BUDGET <= budget <= MAX_BUDGET:
        raise InputError(f"--budget {budget!r}: expected a whole number of evaluations, {MIN_BUDGET} to {MAX_BUDGET}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= 2**32 - 1:
        raise InputError(f"--search-seed {seed!r}: expected a whole number from 0 to {2**32 - 1}")


def optimise(base, factors: list[study.Factor], rule, *, budget: int = 2000, seed: int = 0, engine=None,
             workers: int = 1, progress=None) -> OptimiseResult:
    """Maximise the rule's objective over the factors under ``rule`` (module docstring)."""
    from scipy.optimize import NonlinearConstraint, differential_evolution

    check_search(budget, seed)
    rule = rule if rule.resolved else rule.of(base)
    objective = rule.objective
    study.check_keys(base, factors, rule.time_domain)
    check_ends(base, factors)
    tick = progress or (lambda stage, frac: None)
    maps = aeromaps.load(base)
    _, base_qs = runs.solve([base], rule.speeds_kph, maps)
    runs.check_converged(base_qs, [base])
    base_bal = 100 * base_qs.balance_front[0]
    speeds = sweepmod.stability_speeds(rule.top_speed_kph, rule.margin_kph)
    eng = engine or InProcess()
    search = Search(base, factors, rule, speeds=speeds, maps=maps, base_bal=base_bal, engine=eng, workers=workers,
                    progress=tick, budget=budget)
    data = base.model_dump()
    here = np.array([keymod.get(data, k) for k in search.keys], float)
    base_fig = search.figures(np.array([here]), feasible_only=False, count=False)[0]
    scale = base_fig[LAP] if objective == "laptime" else abs(base_fig[DF])
    search.scale = float(scale) if np.isfinite(scale) and scale > 0 else 1.0
    space = whole_space(search.vars)
    if space and space + (0 if _on_grid(search.vars, here) else 1) <= budget:
        message = _search_whole(search, space)
    else:
        space = 0
        n = len(factors)
        per_key = max(1, min(15, budget // (n * 20)))  # scipy's popsize: members per key, for 20 generations or more
        members = max(5, per_key * n)                  # scipy's own minimum
        maxiter = max(1, budget // members - 1)
        search.members = members
        con = NonlinearConstraint(search.constraint, -np.inf, 0.0)
        res = differential_evolution(search.energy, search.vars.bounds, rng=seed, maxiter=maxiter, popsize=per_key,
                                     tol=0.0, atol=0.0, polish=False, init="latinhypercube", constraints=(con,),
                                     integrality=search.vars.integral, vectorized=True, updating="deferred",
                                     x0=search.vars.encode(here), callback=search.generation)
        message = str(res.message)
    tick("final checks", 0.7)
    evaluated = len(search.store)  # the search's points (the budget bounds them); the final steps' come after
    top, screened = _finalists(search, here)
    top = top[~(top == here[None, :]).all(axis=1)] if top.size else top  # the base is point 0 already
    points = np.vstack([here[None, :], top]) if top.size else here[None, :]

    def later(stage, frac):
        tick(f"final checks: {stage}", 0.7 + 0.3 * frac)

    # the finalists here: a dozen points are one chunk, and a worker would load the time domain's kernels for it
    final = study.run(base, factors, points, rule, progress=later, engine=InProcess(), validated=False)
    out = OptimiseResult(base, factors, objective, final, search.history, evaluated, search.proposed, seed,
                         message, budget=budget, screened=screened, space=space)
    if final.best >= 0:
        out.binding = _binding(search, final.varied[final.best])
    tick("done", 1.0)
    return out


def whole_space(variables: _Variables) -> int:
    """The points of the whole space when every key is stepped or listed (the product of their
    distinct value counts), else 0 (a continuous key: no whole to search)."""
    if variables.integral.all():
        return int(np.prod([v.size for v in variables.values], dtype=object))  # Python's integers: no wrap
    return 0


def _on_grid(variables: _Variables, here: np.ndarray) -> bool:
    """Whether the base's values are a point of the space (else it is one more point evaluated)."""
    return all(np.any(v == x) for v, x in zip(variables.values, here))


def _search_whole(search: Search, space: int) -> str:
    """Every point of the space, evaluated in one batch (the base's figures are in the store
    already), in the history as generation 0; what the report says of how the search stopped."""
    grid = np.array(np.meshgrid(*[np.arange(v.size) for v in search.vars.values], indexing="ij"),
                    float).reshape(len(search.keys), -1)  # (N, S) coordinates: each key's value indices
    search.members = space
    search.constraint(grid)
    return f"the whole space of {space} points was searched"


SCREEN_BLOCK = 64
SCREEN_MAX = 512


def _finalists(search: Search, here: np.ndarray):
    """The best feasible points, each with the keys that buy nothing set back to the base's
    (:func:`_settled`), whose +-tolerance neighbours and scenarios also hold quasi-statically and
    in the linear analysis (:func:`ride_height_sweep.linear_holds`, a block of points in one
    batch), up to FINALISTS of them: the time domain then runs on those only, and no point moves
    after it was screened. Returns (values, (points screened, points that held))."""
    ranked = search.ranked()
    keep, seen, done = [], 0, set()
    for i in range(0, min(len(ranked), SCREEN_MAX), SCREEN_BLOCK):
        found = ranked[i:i + SCREEN_BLOCK]
        settled = _settled(search, found, here)
        # each point as settled, and as found where settling moved it: the settled one goes on if it
        # holds, else the one found (a key set back may cost a neighbour its margin)
        pairs = list(zip(settled, found))
        trial = list(dict.fromkeys(v.tobytes() for pair in pairs for v in pair if v.tobytes() not in done))
        if not trial:
            continue
        block = np.array([np.frombuffer(t) for t in trial]).reshape(-1, found.shape[1])
        cands = list(study.PointSetups(search.base, search.keys, block))
        checks = sweepmod.linear_holds(cands, search.rule, search.speeds, search.maps, search.base_bal, strict=False)
        passed = {t: c.passed for t, c in zip(trial, checks)}
        seen += len(trial)
        for a, b in pairs:
            pick = next((v for v in (a, b) if passed.get(v.tobytes()) and v.tobytes() not in done), None)
            done.update(v.tobytes() for v in (a, b))
            if pick is not None:
                keep.append(pick)
        if len(keep) >= FINALISTS:
            break
    held = len(keep)
    if not keep:  # none held: the best few go on (the nearest misses if none was feasible) to say why
        keep = list(ranked[:FINALISTS // 3]) if len(ranked) else list(search.nearest(FINALISTS // 3))
    return np.array(keep[:FINALISTS]).reshape(-1, len(search.keys)), (seen, held)


def _settled(search: Search, points: np.ndarray, here: np.ndarray) -> np.ndarray:
    """The points with each key that buys nothing set back to the base's value: a key the objective
    does not depend on where the rule holds either way (a mass damper's tuning under a downforce
    objective, say) is left where the search's population drifted; back at the base's value, the
    point is as good and changes less. Key by key, all points at once (quasi-static and linear
    figures, one batch per key: before any screening, which then judges the point as it will be
    written); row for row with ``points``."""
    out = np.array(points, float)
    for j in range(out.shape[1]):
        moved = np.flatnonzero(out[:, j] != here[j])
        if not moved.size:
            continue
        trial = out[moved].copy()
        trial[:, j] = here[j]
        now, back = search.energy_of(search.figures(out[moved], count=False)), search.figures(trial, count=False)
        same = (search.energy_of(back) <= now + 1e-12 * np.abs(now)) & ~(search.violations(back) > 0).any(axis=1)
        out[moved[same], j] = here[j]
    return out


def _binding(search: Search, values: np.ndarray) -> list[tuple[str, str, float, str]]:
    """What stops the pick from scoring higher: each one-step move of one key (either way) that
    would score higher, with the constraint it breaks (the search's figures)."""
    moves = []
    for j in range(len(values)):
        x = search.vars.encode(values)
        for d in (-1.0, 1.0):
            y = x.copy()
            y[j] += d * search.vars.step(j)
            lo, hi = search.vars.bounds[j]
            if lo - 1e-12 <= y[j] <= hi + 1e-12:
                moves.append((j, search.vars.decode(y[None, :])[0]))
    if not moves:
        return []
    pts = np.array([m[1] for m in moves] + [values])
    fig = search.figures(pts, feasible_only=False, count=False)
    e = search.energy_of(fig)
    g = search.violations(fig)
    clear_kph, tol_pct = search.rule.clear_kph, search.rule.balance_tolerance_pct
    better = [(m, fi, gi) for m, fi, ei, gi in zip(moves, fig[:-1], e[:-1], g[:-1]) if ei < e[-1]]
    # a better move the search allows fails the final checks: its neighbours' or scenarios' stability
    loose = [b for b in better if not (b[2] > 0).any()]
    checks = iter(sweepmod.linear_holds(list(study.PointSetups(search.base, search.keys,
                                                               np.array([b[0][1] for b in loose]))),
                                        search.rule, search.speeds, search.maps, search.base_bal, strict=False)
                  if loose else [])
    out = []
    for (j, v), fi, gi in better:
        if (gi > 0).any():
            name = CONSTRAINTS[int(np.argmax(gi > 0))]
            said = {"margin": f"onset {sides(fi[ONSET], clear_kph)} kph, {clear_kph:g} needed",
                    "balance": f"balance moves {sides(fi[SHIFT], tol_pct, 2)} %-points "
                               f"(tolerance {tol_pct:g}; the point or one of its neighbours or scenarios)",
                    "clearance": (f"the floor comes down to {sides(fi[LOW], search.rule.min_clearance_mm, 1)} mm"
                                  if np.isfinite(fi[LOW])
                                  else "the plank touches the ground"),
                    "solve": "no quasi-static equilibrium at a reference speed"}[name]
        else:
            c = next(checks)
            if c.passed:  # better and allowed by the linear checks: the search stopped short of it
                out.append(("unexplored", search.keys[j], float(v[j]), "scores higher and holds the linear checks: "
                            "a larger --budget may find more"))
                continue
            name, said = ("margin" if "porpoises" in c.why else "tolerance"), c.why
        out.append((name, search.keys[j], float(v[j]), said))
    return out
