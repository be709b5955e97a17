"""From a validated setup to the results of each command (no printing, no files written).

Half car and quarter car share these entry points; batches of half-car setups (the sweep) go
through the same functions with several setups at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ridecalc.analysis import aeromaps, porpoising, simulation
from ridecalc.analysis import quasistatic as qs
from ridecalc.analysis import stability_analysis as stability
from ridecalc.errors import ConvergenceError, InputError
from ridecalc.input.config import MIN_DURATION_S, QuarterCarSetup, Setup
from ridecalc.input.mapfile import read_road_profile, read_speed_trace
from ridecalc.physics import car as carmod
from ridecalc.physics import inputs

MM = 1e-3
STABILITY_STEP_KPH = 5.0  # the linear stability's speed step of a verdict (sweep, risk) [kph]


def is_quarter(setup: Setup) -> bool:
    return isinstance(setup, QuarterCarSetup)


# --- quasi-static -----------------------------------------------------------------------------
def car_batch(setups: list[Setup], maps=None) -> carmod.CarBatch:
    """The setups (all of one model) as one batch of parameter records."""
    return aeromaps.batch(setups, maps)


def solve(setups: list[Setup], speed_kph, maps=None):
    """Quasi-static results of a batch of setups of one kind: (batch, result)."""
    b = car_batch(setups, maps)
    return b, qs.solve_model(b, speed_kph)


def convergence_message(setup: Setup, res, b: int = 0) -> str:
    """Where the quasi-static solve failed, and what the car was touching just before: a plank on
    the ground or a bump stop at its end is bottoming, not a numerical failure."""
    bad = np.where(~res.converged[b])[0]
    speeds = ", ".join(f"{res.speed_kph[k]:g}" for k in bad[:8]) + (" ..." if bad.size > 8 else "")
    k0 = int(bad[0])
    last = k0 - 1 if k0 > 0 else k0
    why = []
    if res.plank_contact[b, last] or res.plank_contact[b, k0]:
        why.append("the floor is on the ground (plank contact)")
    if not is_quarter(setup) and res.bump_engaged[b, last].any():
        axles = [n for n, e in zip(("front", "rear"), res.bump_engaged[b, last]) if e]
        why.append(f"the {' and '.join(axles)} bump stop{'s are' if len(axles) > 1 else ' is'} compressed")
    cause = ("; just below it " + " and ".join(why) + ": the car bottoms, there is no equilibrium to find"
             if why else ": no equilibrium near the previous speed's (the branch folds)")
    return f"{setup.name}: the quasi-static solve did not converge at {speeds} kph{cause}"


def implausible_message(setup: Setup, res, b: int = 0) -> str:
    """Where the solve reached aero no car has (balance outside 0-100 %, negative drag), and why."""
    k = int(np.flatnonzero(res.implausible[b])[0])
    bal, drag = 100 * res.balance_front[b, k], res["drag"][b, k]
    what = " and ".join(x for x, bad in ((f"balance {bal:.0f} %", not 0 <= bal <= 100),
                                         (f"drag {drag:.0f} N", drag < 0)) if bad)
    x0, x1, y0, y1 = res.domain
    return (f"{setup.name}: the solve stops at {res.speed_kph[k]:g} kph: the ride heights (FRH "
            f"{res['frh'][b, k] * 1e3:.1f}, RRH {res['rrh'][b, k] * 1e3:.1f} mm) lie {res.outside_by_mm()[b, k]:.1f} mm "
            f"outside the aero map (FRH {x0:g}-{x1:g}, RRH {y0:g}-{y1:g} mm), where its fit gives {what}: no car "
            "has that; extend the map or check the static heights")


def usable(res) -> np.ndarray:
    """(B, K): converged, and no implausible row at this speed or below (a solve stops at the first)."""
    return res.converged & (np.cumsum(res.implausible, axis=1) == 0)


def check_converged(res, setups) -> None:
    bad = ~res.converged
    if bad.any():
        b = int(np.argwhere(bad)[0][0])
        raise ConvergenceError(convergence_message(setups[b], res, b))
    odd = res.implausible
    if odd.any():
        b = int(np.argwhere(odd)[0][0])
        raise ConvergenceError(implausible_message(setups[b], res, b))


# --- stability --------------------------------------------------------------------------------
def stability_of(setups: list[Setup], speed_kph, maps=None, bottoming_ends: bool = False):
    """Modes about each quasi-static equilibrium; a jump of the equilibrium to another branch
    (snap-down) counts as a static divergence from that speed. With ``bottoming_ends`` a speed
    without equilibrium (the car bottoms) is a divergence too, instead of an error: the sweep
    looks past the top speed, where a low setup may run out of travel."""
    b, res = solve(setups, speed_kph, maps)
    if not bottoming_ends:
        check_converged(res, setups)
    sp = np.asarray(speed_kph, float)
    x = res.states(b)
    bad = ~res.converged
    if bad.any():
        # hold the last equilibrium found: no mode changes past the failure, which is the divergence
        for i, k in zip(*np.nonzero(bad)):
            x[i, k] = x[i, k - 1] if k > 0 else x[i, k]
    st = stability.analyse(b, x, sp)
    fold = res.fold
    for i in range(len(setups)):
        if fold[i].any():
            k = int(np.argmax(fold[i]))
            if not np.isfinite(st.divergence_kph[i]) or sp[k] < st.divergence_kph[i]:
                st.divergence_kph[i] = sp[k]
    return st, res


def stability_speeds(top_kph: float, margin_kph: float) -> np.ndarray:
    """0 kph to the top speed plus the margin (and a little past it, so that a margin is a number)."""
    hi = top_kph + max(margin_kph, 0.0) + STABILITY_STEP_KPH * 4
    speeds = np.arange(0.0, hi + 1e-9, STABILITY_STEP_KPH)
    return np.unique(np.concatenate([speeds, [top_kph, top_kph + margin_kph]]))


# --- time domain ------------------------------------------------------------------------------
def speed_trace(setup: Setup) -> inputs.SpeedTrace:
    m = setup.manoeuvre
    if m.type == "ramp":
        return inputs.ramp(m.from_kph, m.to_kph, m.duration_s)
    if m.type == "constant":
        return inputs.constant(m.speed_kph, m.duration_s)
    if m.type == "log":
        from ridecalc.analysis import logs

        run = logs.load(m)
        return inputs.SpeedTrace(run.t_s, run.v_m_s)
    t, v = read_speed_trace(m.file)
    return inputs.SpeedTrace(t, v / 3.6)


def road_spec(setup: Setup, seed: int | None = None) -> inputs.RoadSpec:
    """The setup's road; ``seed`` replaces its roughness seed (an ensemble's other roads)."""
    r = setup.road
    bumps = tuple(inputs.Bump(b.height_mm * MM, b.length_m, b.at_m, b.at_s) for b in r.bumps)
    profile = read_road_profile(r.file) if r.file else None
    gd, scale, s = 0.0, 0.0, 1
    if r.roughness is not None:
        rough = r.roughness
        gd = rough.gd_n0_m3 if rough.gd_n0_m3 is not None else inputs.ISO8608_GD[rough.iso8608_class or "A"]
        scale, s = rough.scale, rough.seed
    return inputs.RoadSpec(bumps, profile, gd, scale, s if seed is None else seed)


def road_seeds(setup: Setup, seeds: int | None = None) -> list[int]:
    """The roughness seeds of the ensemble: the setup's seed and the next ones (``seeds`` of them,
    default ``road.roughness.seeds``); one road when there is no roughness to vary."""
    rough = setup.road.roughness
    if rough is None or rough.scale == 0:
        return [rough.seed if rough is not None else 1]
    n = rough.seeds if seeds is None else int(seeds)
    return [(rough.seed + k) % 2**32 for k in range(n)]


@dataclass
class SimOutcome:
    sim: simulation.SimResult  # runs road-major: run k * B + b is setup b on road k (the first B: the setup's own seed)
    trend: np.ndarray          # (B, 4, samples): quasi-static frh, rrh [mm], pitch [deg], downforce [N]
    verdicts: list             # per setup, over the ensemble of roads (porpoising.ensemble)
    setups: list
    batch: carmod.CarBatch
    seeds: list = None         # the roads' roughness seeds
    runs: list = None          # per run: its own verdict

    def static_travel_m(self, b: int) -> tuple[float, float]:
        """Static wheel travel of setup ``b``, front and rear: the zero of the reported travels
        (a quarter car has one corner, reported in both)."""
        rear = self.batch.corner.shape[1] - 1
        return float(self.batch.col("w_static", 0)[b]), float(self.batch.col("w_static", rear)[b])

    def mass_damper_travel_mm(self, b: int) -> np.ndarray | None:
        """Setup ``b``'s mass damper's travel from its rest on the body over each road, (roads,
        samples) [mm] (its absolute value); None without a mass damper."""
        if not (self.sim.model.extras and self.batch.col("md_mass")[b] > 0):
            return None
        return np.abs(self.sim["md_travel"][b::len(self.setups)]) / 1e-3

    def mean_downforce_n(self, b: int) -> tuple[float, float]:
        """Mean downforce over the run, in the time domain and quasi-statically at the same speeds:
        what the oscillation costs on average."""
        td = self.sim["aero_f"][b] + self.sim["aero_r"][b]
        return float(td.mean()), float(self.trend[b, 3].mean())


def _trend(b, sim):
    """Quasi-static frh, rrh, pitch and downforce at each sample's speed (detection removes the
    first three as the slow part of the motion); one interpolation per channel for the batch."""
    lo, hi = float(sim.speed_kph.min()), float(sim.speed_kph.max())
    grid = np.arange(np.floor(lo), np.ceil(hi) + 1.0, 1.0)
    chans = qs.solve_model(b, grid).trend()
    # every sample's position on the 1 kph grid, found once for the whole batch
    u = np.clip(sim.speed_kph - grid[0], 0.0, grid.size - 1.0)
    i = np.minimum(np.floor(u).astype(np.int64), grid.size - 2) if grid.size > 1 else np.zeros(u.size, np.int64)
    w = u - i if grid.size > 1 else np.zeros(u.size)
    j = np.minimum(i + 1, grid.size - 1)
    return _lerp(np.ascontiguousarray(np.stack(chans, axis=1), dtype=np.float64), i, j, w)


@njit(cache=True, parallel=True)
def _lerp(c, i, j, w):
    """``c[b, k, i] (1 - w) + c[b, k, j] w`` for every run b and channel k: the trend at each sample
    (the same arithmetic as numpy's, in one pass without temporaries; the runs on every core: a
    big batch's output is 16 M values per 1,000 runs)."""
    nb, nk, ns = c.shape[0], c.shape[1], i.shape[0]
    out = np.empty((nb, nk, ns))
    for b in prange(nb):
        for k in range(nk):
            for n in range(ns):
                out[b, k, n] = c[b, k, i[n]] * (1.0 - w[n]) + c[b, k, j[n]] * w[n]
    return out


def simulate(setups: list[Setup], maps=None, duration_s: float | None = None, seeds: int | None = None) -> SimOutcome:
    """Time-domain run of every setup (same manoeuvre and road as the first) on each road of the
    seed ensemble (see :func:`road_seeds`), and their verdicts."""
    s0 = setups[0]
    trace = speed_trace(s0)
    dur = duration_s or trace.duration_s
    if dur < MIN_DURATION_S:
        raise InputError(f"{s0.name}: a time-domain run of {dur:g} s is too short to say anything: at least "
                         f"{MIN_DURATION_S:g} s (--duration, manoeuvre.duration_s or the speed trace)")
    quarter = is_quarter(s0)
    if not quarter and len({s.wheelbase_m for s in setups}) > 1:
        raise InputError("a time-domain batch shares one road, so its setups must share one wheelbase")
    L = 0.0 if quarter else s0.wheelbase_m
    seed_list = road_seeds(s0, seeds)
    roads = [road_spec(s0, k) for k in seed_list]
    nb, nr = len(setups), len(roads)
    members = (np.tile(np.arange(nb), nr), np.repeat(np.arange(nr), nb))
    b = car_batch(setups, maps)

    def integrate(step_s: float):
        drives = [inputs.drive(trace, road, L, step_s, dur) for road in roads]
        return simulation.run(b, drives, s0.integration.output_step_s, runs=members)

    sim = integrate(s0.integration.step_s)
    if not np.all(np.isfinite(sim.data)):
        raise ConvergenceError(_divergence(sim, integrate(s0.integration.step_s / 2), s0.integration.step_s,
                                           lambda run, v_kph: fastest_rate(setups[members[0][run]], v_kph, maps)))
    trend = _trend(b, sim)
    per_run = _detect(sim, b, setups, members[0], trend[members[0], :3], sim.speed_kph, quarter)
    verdicts = [porpoising.ensemble(per_run[i::nb]) for i in range(nb)]
    return SimOutcome(sim, trend, verdicts, list(setups), b, seed_list, per_run)


def _detect(sim, b, setups, setup_of, trend, speed_kph, quarter: bool) -> list:
    """Verdict of every run of ``sim`` (run m is setup ``setup_of[m]``, its slow trend ``trend[m]``)."""
    thr = [porpoising.Thresholds.of(s.porpoising) for s in setups]
    if quarter:
        pitch = np.zeros((setup_of.size, sim.t_s.size))
    else:
        pitch = rake_deg(sim, slice(None), b.col("wheelbase")[setup_of, None])
    return porpoising.detect_batch(
        sim.t_s, speed_kph, sim["frh"] / MM, sim["rrh"] / MM, pitch, sim["accel"], trend, sim["plank"],
        sim["tyre_f"], sim["tyre_r"], [thr[i] for i in setup_of], quarter, seat_accel_g=sim["accel_seat"])


# Kerb strikes: a raised-cosine bump KERB_LENGTH_M long, met KERB_AT_S into a constant-speed run
# of KERB_RUN_S on an otherwise flat road, at each of these heights.
KERB_HEIGHTS_MM = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0)
KERB_LENGTH_M = 1.0
KERB_AT_S = 1.0
KERB_RUN_S = 6.0


def kerb_thresholds(setup: Setup, speed_kph, heights_mm=KERB_HEIGHTS_MM, maps=None) -> np.ndarray:
    """At each speed, the smallest kerb height [mm] (of ``heights_mm``) that sets off sustained
    porpoising of a car that is otherwise at rest in its equilibrium; NaN when none of them does
    (or there is no equilibrium at that speed). All speeds and heights run as one batch."""
    sp = np.asarray(speed_kph, float)
    hs = np.asarray(sorted(heights_mm), float)
    quarter = is_quarter(setup)
    b, res = solve([setup], sp, maps)
    ok = res.converged[0]
    eq = res.states(b)[0]
    trend_k = np.stack([c[0] for c in res.trend()[:3]], axis=1)
    L = 0.0 if quarter else setup.wheelbase_m
    out = np.full(sp.size, np.nan)
    ks = np.flatnonzero(ok & (sp > 0))
    if ks.size == 0:
        return out
    pairs = [(k, h) for k in ks for h in hs]
    step = setup.integration.step_s
    drives = [inputs.drive(inputs.constant(sp[k], KERB_RUN_S),
                           inputs.RoadSpec(bumps=(inputs.Bump(h * MM, KERB_LENGTH_M, None, KERB_AT_S),)),
                           L, step, KERB_RUN_S) for k, h in pairs]
    n = len(pairs)
    kk = np.array([k for k, _ in pairs])
    members = (np.zeros(n, np.int64), np.arange(n))
    sim = simulation.run(b, drives, setup.integration.output_step_s, eq[kk].copy(), runs=members)
    trend = np.repeat(trend_k[kk][:, :, None], sim.t_s.size, axis=2)
    speeds = np.repeat(sp[kk][:, None], sim.t_s.size, axis=1)
    finite = np.isfinite(sim.data).all(axis=(1, 2))
    sim.data[~finite] = 0.0
    hit = np.array([v.porpoising for v in _detect(sim, b, [setup], members[0], trend, speeds, quarter)])
    hit |= ~finite  # a strike that makes the motion grow without bound has set it off too
    for k in ks:
        mine = np.flatnonzero((kk == k) & hit)
        if mine.size:
            out[k] = pairs[mine[0]][1]
    return out


def kerb_column(setup: Setup, st, b: int = 0) -> np.ndarray:
    """Per speed of a stability result: 0 where the car is linearly unstable (it needs no kerb),
    else the smallest kerb that sets it off (:func:`kerb_thresholds`; NaN: none does, or 0 kph)."""
    stable = st.stable[b]
    out = np.where(stable, np.nan, 0.0)
    probe = stable & (st.speed_kph > 0)
    out[probe] = kerb_thresholds(setup, st.speed_kph[probe])
    return out


RK4_REAL_LIMIT = 2.78  # |h lambda| up to which RK4 is stable for a real (damped) root


def fastest_rate(setup, v_kph: float, maps=None) -> float:
    """The largest |eigenvalue| [1/s] of the setup's linearisation about its equilibrium at
    ``v_kph``: its fastest motion, which a fixed RK4 step must resolve; NaN where it has no
    equilibrium there."""
    try:
        b, res = solve([setup], [v_kph], maps)
    except (InputError, ConvergenceError):
        return float("nan")
    if not res.converged.all():
        return float("nan")
    x = np.ascontiguousarray(res.states(b))
    jac = np.zeros(x.shape[:2] + (x.shape[2], x.shape[2]))
    stability.jacobians(b.arrays, x, np.array([v_kph / 3.6]), jac)
    if not np.isfinite(jac).all():
        return float("nan")
    return float(np.abs(np.linalg.eigvals(jac[0, 0])).max())


def _divergence(sim, half, step_s: float, rate_at=None) -> str:
    """Why a run blew up. A motion faster than the step resolves (the linearisation's largest
    |eigenvalue| ``rate_at(run, kph)`` past RK4's limit) is the integrator's, whatever half the
    step does; else, from the same run at half the step: a physical growth diverges at half the
    step too, at about the same time; a numerical instability of the integrator does not."""
    def first_bad(r):
        bad = ~np.isfinite(r.data).all(axis=1)  # (runs, samples)
        if not bad.any():
            return None
        at = np.where(bad.any(axis=1), np.argmax(bad, axis=1), bad.shape[1])
        return int(np.argmin(at)), int(at.min())   # the run that blew up first, and when

    run, i = first_bad(sim)
    t, v = float(sim.t_s[i]), float(sim.speed_kph[i])
    rate = rate_at(run, v) if rate_at is not None else float("nan")
    if np.isfinite(rate) and rate * step_s > RK4_REAL_LIMIT:
        need = 0.8 * RK4_REAL_LIMIT / rate           # with room: the motion is faster on the way
        digit = 10.0 ** np.floor(np.log10(need) - 1)
        need = np.floor(need / digit) * digit        # two significant digits, rounded down
        return (f"the time-domain run diverged at t = {t:.2f} s ({v:.0f} kph): the car's fastest motion there moves "
                f"on a time scale of {1e3 / rate:.3g} ms, too fast for integration.step_s = {step_s:g} s (a stiff damper or a light "
                f"mass; the stability analysis judges the car): a numerical instability; set integration.step_s to "
                f"{need:.2g} s or less")
    later = first_bad(half)
    if later is None:
        return (f"the time-domain run diverged at t = {t:.2f} s ({v:.0f} kph) with integration.step_s = {step_s:g} s "
                f"but not at half that step: a numerical instability; set integration.step_s to {step_s / 2:g} or less")
    j = later[1]
    return (f"the motion grows without bound from about t = {float(half.t_s[j]):.2f} s ({float(half.speed_kph[j]):.0f} kph), "
            f"at integration.step_s = {step_s:g} s and at half of it alike: the car itself is unstable there "
            "(look at its damping and the stability analysis), not the integration")


def rake_deg(sim: simulation.SimResult, i, wheelbase_m) -> np.ndarray:
    """Pitch as rake angle [deg] of run(s) ``i`` (an index or a slice; ``wheelbase_m`` broadcast
    against them), as in the quasi-static output: atan((RRH - FRH) / L)."""
    d = sim["rrh"][i] - sim["frh"][i]
    if np.ndim(d) == 0:
        return np.degrees(np.arctan(d / wheelbase_m))
    np.divide(d, wheelbase_m, out=d)  # in place (a batch's rake is 4 M values per 1,000 runs)
    return np.degrees(np.arctan(d, out=d), out=d)
