"""Static ride-height sweep (SPEC section 6): what each front x rear static ride height buys and risks.

Every grid point is the base setup at other static ride heights (the decay reference follows the
static heights when it is ``static``, as in the paper). All points run as one batch: the
quasi-static solve at the reference speeds, the linear stability from 0 kph to the top speed,
and the time-domain run of the setup's manoeuvre on its road.

Recommendation: among the points that porpoise neither in the stability analysis nor in the time
domain below the top speed, and whose balance stays within the tolerance of the base setup's at
every reference speed, the one with the most downforce at the decision speed (the last
reference speed unless given).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ridecalc import car as carmod
from ridecalc import runs
from ridecalc.config import HalfCarSetup
from ridecalc.errors import InputError

STABILITY_STEP_KPH = 5.0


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
    stab_onset_kph: np.ndarray
    stab_hz: np.ndarray
    stab_mode: list
    td: list                      # verdicts or None
    top_kph: float
    base_index: int
    decision_kph: float
    tolerance_pct: float
    base_balance_pct: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (R,) the base setup's own
    eligible: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    best: int = -1
    shape: tuple = (0, 0)

    @property
    def balance_shift_pct(self) -> np.ndarray:
        return self.balance_pct - self.base_balance_pct[None, :]

    def porpoises(self) -> np.ndarray:
        """Porpoising below the top speed, by either verdict."""
        stab = np.isfinite(self.stab_onset_kph) & (self.stab_onset_kph < self.top_kph)
        td = np.array([v is not None and v.porpoising and v.onset_kph < self.top_kph for v in self.td])
        return stab | td


def recommend(downforce_at_decision: np.ndarray, porpoises: np.ndarray, max_shift_pct: np.ndarray,
              tolerance_pct: float) -> tuple[np.ndarray, int]:
    """The rule of SPEC section 6: eligible points and the index of the best (-1 if none)."""
    eligible = ~porpoises & (max_shift_pct <= tolerance_pct + 1e-12)
    if not eligible.any():
        return eligible, -1
    return eligible, int(np.flatnonzero(eligible)[np.argmax(downforce_at_decision[eligible])])


def run(base: HalfCarSetup, grid: Grid, ref_kph: list[float], top_kph: float, tolerance_pct: float,
        decision_kph: float | None = None, time_domain: bool = True,
        progress: Callable[[str, float], None] | None = None) -> SweepResult:
    """Run the whole grid as one batch. ``progress(stage, fraction)`` is told how far it got."""
    tick = progress or (lambda stage, frac: None)
    f0, r0 = base.static_ride_height_mm.front, base.static_ride_height_mm.rear
    ff, rr = np.meshgrid(grid.front_mm, grid.rear_mm, indexing="ij")
    frh = ff.ravel() if grid.absolute else f0 + ff.ravel()
    rrh = rr.ravel() if grid.absolute else r0 + rr.ravel()
    if (frh <= 0).any() or (rrh <= 0).any():
        raise InputError(f"sweep: the grid reaches static ride heights <= 0 mm (front {frh.min():g}, rear {rrh.min():g})")
    setups = [carmod.with_static_heights(base, float(a), float(b)) for a, b in zip(frh, rrh)]
    # the grid point marked "base" is the one nearest to the base setup (on it with offset grids)
    base_index = int(np.argmin(np.hypot(frh - f0, rrh - r0)))
    maps = carmod.load_maps(base)
    decision = float(decision_kph if decision_kph is not None else ref_kph[-1])
    ref = sorted(set(float(v) for v in list(ref_kph) + [top_kph, decision]))
    tick("quasi-static", 0.0)
    b, qsres, _ = runs.solve(setups, ref, maps)
    runs.check_converged(qsres, setups)
    fz = qsres["aero_f"] + qsres["aero_r"]
    tick("stability", 0.1)
    speeds = np.arange(0.0, top_kph + 1e-9, STABILITY_STEP_KPH)
    if speeds[-1] < top_kph:
        speeds = np.append(speeds, top_kph)
    st, _ = runs.stability_of(setups, speeds, maps)
    tick("time domain", 0.4)
    td = [None] * len(setups)
    if time_domain:
        td = runs.simulate(setups, maps).verdicts
    tick("done", 1.0)
    res = SweepResult(base, frh, rrh, frh - f0, rrh - r0, ref, fz, qsres["drag"], 100 * qsres.balance_front,
                      qsres.plank_contact.any(axis=1), st.onset_kph, st.onset_hz, st.onset_mode, td, top_kph,
                      base_index, decision, tolerance_pct, shape=ff.shape)
    _, base_qs, _ = runs.solve([base], ref, maps)
    res.base_balance_pct = 100 * base_qs.balance_front[0]
    shift = np.abs(res.balance_shift_pct).max(axis=1)
    res.eligible, res.best = recommend(fz[:, ref.index(decision)], res.porpoises(), shift, tolerance_pct)
    return res
