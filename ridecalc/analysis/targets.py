"""The inverse of ``solve``: the static heights, or any numeric keys, that give target dynamic
ride heights and balance at a speed (``ridecalc target``), as the paper's engineers used the
quasi-static model at the track.

Each target (FRH, RRH [mm], front balance [%] at ``at_kph``) is matched by one unknown: the keys
named with ``by`` first, then the static heights of the ride-height targets they leave (``--frh``
by the static FRH, ``--rrh`` by the static RRH). scipy's ``root`` (``hybr``, Powell's hybrid
method) solves them jointly; its Jacobian is one batch through the quasi-static solver (the
point and a step in each unknown), each solve continued from 0 kph and checked converged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ridecalc.analysis import runs, study
from ridecalc.analysis.setups import with_values
from ridecalc.errors import ConvergenceError, InputError
from ridecalc.input import keys as keymod
from ridecalc.input.config import HalfCarSetup

STATIC = {"frh": "static_ride_height_mm.front", "rrh": "static_ride_height_mm.rear"}
TOLERANCE = {"frh": 1e-3, "rrh": 1e-3, "balance": 1e-3}  # mm, mm, %-points
STEP_MM = 0.01          # the Jacobian's step in a static height
STEP_REL = 1e-4         # ... in any other key, relative (absolute at 0: 1e-4)
CONTINUATION_KPH = 10.0  # the solve's speeds up to the target's: its continuation


@dataclass
class TargetResult:
    base: HalfCarSetup
    setup: HalfCarSetup                 # the base with the new values
    at_kph: float
    keys: list[str]
    before: list[float]
    after: list[float]
    targets: dict                       # "frh" / "rrh" [mm], "balance" [%] -> asked
    achieved: dict                      # -> what the new setup gives at at_kph
    figures: dict = field(default_factory=dict)   # (which, speed) -> {figure: value}; which: base | new
    evaluations: int = 0

    @property
    def changes(self) -> list[float]:
        return [b - a for a, b in zip(self.before, self.after)]


def _figures(qs, k: int, b: int = 0) -> dict:
    fz = qs["aero_f"][b, k] + qs["aero_r"][b, k]
    drag = qs["drag"][b, k]
    return {"frh_mm": qs["frh"][b, k] * 1e3, "rrh_mm": qs["rrh"][b, k] * 1e3, "downforce_n": fz, "drag_n": drag,
            "balance_front_pct": 100 * qs.balance_front[b, k], "efficiency": fz / drag if drag > 0 else np.nan}


def _speeds(at_kph: float, extra: float = 0.0) -> list[float]:
    top = max(at_kph, extra)
    sp = list(np.arange(0.0, top, CONTINUATION_KPH)) + [at_kph, extra]
    return sorted(set(float(v) for v in sp if v <= top))


def _maps_vary(keys: list[str]) -> bool:
    return any(study.is_map_key(k) for k in keys)


def _values(base: HalfCarSetup, keys: list[str]) -> np.ndarray:
    """The setup's value of each unknown, every key checked (once each, there, a number)."""
    if len(set(keys)) != len(keys):
        raise InputError("target: each --by key once")
    data = base.model_dump()
    return np.array([float(keymod.number_at(data, k, f"--by {k}", " (a wing's angle is aero.wings.N.angle_deg)"))
                     for k in keys])


def solve_target(base: HalfCarSetup, at_kph: float, frh_mm: float | None = None, rrh_mm: float | None = None,
                 balance_pct: float | None = None, by: list[str] | tuple = (), scenario: str | None = None) -> TargetResult:
    """The setup that gives ``frh_mm``, ``rrh_mm`` and ``balance_pct`` (any of them) at ``at_kph``;
    with ``scenario``, gives them in that scenario of the setup (the values found are the setup's
    own, what the pad shows: the scenario's changes come on top, as they would at the track)."""
    from scipy.optimize import root

    targets = {n: float(v) for n, v in (("frh", frh_mm), ("rrh", rrh_mm), ("balance", balance_pct)) if v is not None}
    keys = _unknowns(targets, list(by), balance_pct is not None)
    x0 = _values(base, keys)
    problem = _Problem(base, at_kph, targets, keys, x0, scenario)
    try:
        _, j0 = problem(x0)
    except (InputError, ConvergenceError) as exc:
        raise InputError(f"target: the setup itself cannot be solved at {at_kph:g} kph ({exc})") from None
    names = problem.names
    for k, col in zip(keys, j0.T):
        if not np.any(np.abs(col) > 1e-9):
            raise InputError(f"target: {', '.join(names)} at {at_kph:g} kph {'do' if len(names) > 1 else 'does'} not "
                             f"depend on {k} (the quasi-static "
                             "model does not use it there): name another --by key")
    try:
        sol = root(problem, x0, jac=True, method="hybr", options={"xtol": 1e-12})
    except (InputError, ConvergenceError) as exc:
        why = str(exc).replace("--vary at ", "at ")
        raise InputError(f"target: not reachable from {base.name}: on the way the setup left what it can be "
                         f"({why}); " + _advice(names, keys)) from None
    r = problem.residuals(sol.x[None, :])[0]
    bad = [n for n, v in zip(names, r) if abs(v) > TOLERANCE[n]]
    if bad:
        raise InputError(f"target: no solution found from {base.name} ({' '.join(sol.message.split())}; still "
                         + ", ".join(f"{n} {v:+.3g}" for n, v in zip(names, r)) + " off): " + _advice(names, keys))
    new = with_values(base, dict(zip(keys, sol.x)), base.name)
    out = TargetResult(base, new, at_kph, keys, list(x0), [float(v) for v in sol.x], targets, {},
                       evaluations=problem.count)
    _figures_of(out, problem)
    out.achieved = {n: targets[n] + v for n, v in zip(names, r)}
    return out


def _unknowns(targets: dict, by: list[str], balance: bool) -> list[str]:
    """The keys solved for: the ``by`` keys, then the static heights of the ride-height targets they
    leave (an InputError when there is nothing to reach or not one unknown per target)."""
    if not targets:
        raise InputError("target: give what to reach: --frh MM, --rrh MM and/or --balance PCT")
    if balance and not by:
        raise InputError("target --balance needs --by KEY: the key that moves the balance (e.g. a wing's "
                         "aero.wings.0.angle_deg, or aero.balance.reference_front_pct)")
    if len(by) > len(targets):
        raise InputError(f"target: {len(by)} --by keys for {len(targets)} target(s): one unknown per target")
    return by + [STATIC[n] for n in ("frh", "rrh") if n in targets][: len(targets) - len(by)]


class _Problem:
    """The targets' residuals at the unknowns' values and their Jacobian (forward differences), each
    evaluation one batch through the quasi-static solver where the maps are shared (called as
    scipy's ``root`` calls it: ``x -> (residuals, Jacobian)``)."""

    def __init__(self, base, at_kph: float, targets: dict, keys: list[str], x0, scenario: str | None):
        from ridecalc.analysis import scenarios

        self.base, self.targets, self.keys, self.names = base, targets, keys, list(targets)
        self.within = (lambda s: s) if scenario is None else (lambda s: scenarios.apply(s, scenario))
        self.maps = None if _maps_vary(keys) else runs.car_batch([base]).maps
        x0_, x1_, y0_, y1_ = (self.maps or runs.car_batch([base]).maps).czs.domain
        for n, lo, hi in (("frh", x0_, x1_), ("rrh", y0_, y1_)):
            if n in targets and not lo <= targets[n] <= hi:
                raise InputError(f"target: {n.upper()} {targets[n]:g} mm lies outside the aero map ({n.upper()} "
                                 f"{lo:g}-{hi:g} mm): the maps cannot tell what the car does there")
        self.at_kph = at_kph
        self.speeds = _speeds(at_kph, base.top_speed_kph)
        self.k_at = self.speeds.index(at_kph)
        self.steps = np.array([STEP_MM if k in STATIC.values() else STEP_REL * max(abs(v), 1.0)
                               for k, v in zip(keys, x0)])
        self.count = 0

    def solve(self, points):
        """The quasi-static results of the base at each row of ``points`` (one batch where the maps
        are shared)."""
        base = self.base
        setups = [self.within(with_values(base, dict(zip(self.keys, p)), f"{base.name} [target]")) for p in points]
        self.count += len(setups)
        if self.maps is not None:
            return [runs.solve(setups, self.speeds, self.maps)[1]], [(0, b) for b in range(len(setups))]
        out = [runs.solve([s], self.speeds)[1] for s in setups]  # a map key: each its own maps
        return out, [(i, 0) for i in range(len(setups))]

    def residuals(self, points):
        res, where = self.solve(points)
        r = np.empty((len(points), len(self.names)))
        for row, (i, b) in enumerate(where):
            q = res[i]
            if not q.converged[b, : self.k_at + 1].all():
                raise ConvergenceError(runs.convergence_message(self.base, q, b))
            got = _figures(q, self.k_at, b)
            r[row] = [got[{"frh": "frh_mm", "rrh": "rrh_mm", "balance": "balance_front_pct"}[n]] - self.targets[n]
                      for n in self.names]
        return r

    def __call__(self, x):
        pts = np.vstack([x, x + np.diag(self.steps)])
        r = self.residuals(pts)
        return r[0], ((r[1:] - r[0]) / self.steps[:, None]).T


def _figures_of(out: TargetResult, problem: _Problem) -> None:
    """The base's and the new setup's figures at the target speed and at top speed (in the scenario
    the targets are in); the new setup's dynamic heights must lie inside the aero map."""
    at_kph, speeds = out.at_kph, problem.speeds
    for which, s in (("base", out.base), ("new", out.setup)):
        _, q = runs.solve([problem.within(s)], speeds)
        for v in (at_kph, out.base.top_speed_kph):
            out.figures[(which, v)] = _figures(q, speeds.index(v))
        if which == "new":
            if not q.converged[0].all():
                out.figures[("new", "top_failure")] = runs.convergence_message(s, q)
            x0_, x1_, y0_, y1_ = q.domain
            f, rr = out.figures[("new", at_kph)]["frh_mm"], out.figures[("new", at_kph)]["rrh_mm"]
            if not (x0_ <= f <= x1_ and y0_ <= rr <= y1_):
                raise InputError(f"target: FRH {f:.1f} / RRH {rr:.1f} mm at {at_kph:g} kph lie outside the aero map "
                                 f"(FRH {x0_:g}-{x1_:g}, RRH {y0_:g}-{y1_:g} mm): the maps cannot tell what the car "
                                 "does there")


def _advice(names: list[str], keys: list[str]) -> str:
    return ("the bump stops may carry the load (a lower dynamic height then needs a softer bump stop or a larger "
            "gap), or the key cannot move the figure that far within its range: try other --by keys"
            if any(n in ("frh", "rrh") for n in names) else
            "the key cannot move the balance that far within its range: try another --by key")
