"""Lap time of a setup, porpoising included (no printing, no files written).

1. The quasi-static solver gives the setup's downforce and drag at every speed; the point-mass lap
   of :mod:`ridecalc.analysis.point_mass_lap` runs on them.
2. The time-domain model then drives that lap's own speed trace (braking and acceleration, so the
   inertial pitch, on the setup's road and seed ensemble). The grip its tyre loads give and its
   drag, averaged over ``AVERAGE_S`` (two porpoising cycles) and over the roads, against the
   quasi-static values at the same speed, scale the lap's downforce and drag point by point (see
   below); the lap runs again, and so on until the lap time moves less than ``CONVERGED_S``.
3. Where the time-domain run porpoises (sustained over the thresholds, as ``simulate`` decides it)
   is reported by distance, with the vertical acceleration the driver gets there.

The time domain's aero enters the lap through the grip it leaves: the tyre loads it computes, with
the tyres' load sensitivity, averaged, give the steady downforce of equal grip. An oscillating
load grips less than a steady one of the same mean, which is what porpoising costs in corners and
under braking; on a straight it costs only its drag.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ridecalc.analysis import aeromaps
from ridecalc.analysis import point_mass_lap as lapmod
from ridecalc.analysis import porpoising, runs, simulation
from ridecalc.errors import ConvergenceError, InputError
from ridecalc.input.config import HalfCarSetup
from ridecalc.input.mapfile import read_track
from ridecalc.physics import inputs

AVERAGE_S = 0.3
PEDAL_S = 0.2
CONVERGED_S = 0.01
MAX_ITERATIONS = 8
GRID_KPH = np.arange(0.0, 400.0 + 1e-9, 10.0)
MM = 1e-3


def track_of(setup: HalfCarSetup, path: str | Path | None = None) -> lapmod.Track:
    """The track named on the command line, else the setup's ``lap.track``."""
    ref = setup.lap.track
    if path is None and ref is None:
        raise InputError(f"{setup.name}: no track: give --track FILE or lap.track.file in the car or setup")
    kind, a, b = read_track(path if path is not None else ref.file)
    sectors = ref.sectors if ref is not None else 3
    step = setup.lap.step_m

    def build():
        if kind == "xy":
            t = lapmod.track_from_xy(a, b, step_m=step, sectors=sectors)
        else:
            t = lapmod.track_from_curvature(a, b, step_m=step, sectors=sectors)
        return [t.s_m.tolist(), t.curvature_1_m.tolist(), t.length_m, list(t.sector_ends_m)]

    # the race line's spline fit (and scipy.interpolate's import) once per line and step, kept with
    # the kernels: JSON floats come back exactly, so the lap is the same to the bit
    import hashlib

    from ridecalc import kernel_cache

    digest = hashlib.sha256(kind.encode() + a.tobytes() + b.tobytes()).hexdigest()[:20]
    s_m, kappa, length, ends = kernel_cache.remembered(f"track {digest} {step!r} {sectors} {lapmod.KNOT_M!r}", build)
    return lapmod.Track(np.asarray(s_m, float), np.asarray(kappa, float), float(length), tuple(ends))


def lap_car(setup: HalfCarSetup, maps=None) -> lapmod.LapCar:
    """The point mass with the setup's quasi-static downforce and drag from 0 kph up to the last
    speed where it has an equilibrium (beyond, the lap extrapolates with v^2)."""
    car, _ = _lap_car_and_heights(setup, maps)
    return car


def _lap_car_and_heights(setup: HalfCarSetup, maps=None):
    _, res = runs.solve([setup], GRID_KPH, maps)
    car = car_from(setup, res, 0)
    if car is None:
        raise InputError(f"{setup.name}: no quasi-static equilibrium up to {GRID_KPH[4]:g} kph: "
                         "the lap needs the car's aero up to its top speed")
    n = car.speeds_m_s.size
    return car, (res["frh"][0, :n] / MM, res["rrh"][0, :n] / MM)


def car_from(setup: HalfCarSetup, res, i: int) -> lapmod.LapCar | None:
    """The point mass of setup ``i`` of a quasi-static solve on GRID_KPH, up to its last converged
    speed; None when that is below 40 kph."""
    ok = res.converged[i]
    last = int(np.argmin(ok)) if not ok.all() else ok.size
    if last < 5:
        return None
    c = setup.lap
    return lapmod.LapCar(setup.mass.total_kg, c.power_kw * 1e3, c.drivetrain_efficiency, c.tyre_grip,
                         c.grip_load_sensitivity, c.braking_limit_g, c.rolling_resistance, GRID_KPH[:last] / 3.6,
                         (res["aero_f"] + res["aero_r"])[i, :last], res["drag"][i, :last])


@dataclass
class Porpoise:
    """A stretch of the lap where the car porpoises."""

    start_m: float
    end_m: float
    peak_rh_pp_mm: float
    peak_accel_g: float


BRAKING_G = 0.5  # "under braking": where the lap decelerates harder than this


@dataclass
class LapOutcome:
    setup: HalfCarSetup
    quasi_static: lapmod.LapResult     # the lap on the quasi-static aero
    lap: lapmod.LapResult              # with the time domain's aero (or the same without it)
    iterations: int
    stretches: list                    # Porpoise
    trace: dict | None                 # time-domain channels by track point (first road)
    car: lapmod.LapCar | None = None
    qs_heights_mm: tuple | None = None # quasi-static frh, rrh on the car's speed grid
    plank_contacts: list | None = None # (start_m, end_m) where the plank touches (time domain, first road)

    def lowest_mm(self, braking_g: float = BRAKING_G) -> dict:
        """The lowest FRH and RRH over the lap, and where the car brakes harder than ``braking_g``."""
        ch = self.channels()
        v = self.lap.speed_m_s
        dv = np.diff(np.append(v, v[0])) * v / self.lap.track.ds_m / lapmod.G  # g, each point's step
        brake = dv < -braking_g
        out = {"min_frh_mm": float(ch["frh_mm"].min()), "min_rrh_mm": float(ch["rrh_mm"].min())}
        for k in ("frh", "rrh"):
            out[f"min_{k}_braking_mm"] = float(ch[f"{k}_mm"][brake].min()) if brake.any() else float("nan")
        return out

    def channels(self) -> dict:
        """Per track point: what the lap used, and the ride heights and vertical acceleration
        (time domain when it ran, else quasi-static at the point's speed and 0 g)."""
        r = self.lap
        v = r.speed_m_s
        out = {"distance_m": r.track.s_m, "time_s": r.time_s, "speed_kph": v * 3.6,
               "curvature_1_per_m": r.track.curvature_1_m, "downforce_n": r.downforce_n, "drag_n": r.drag_n}
        if self.trace is not None:
            out |= {k: self.trace[k] for k in ("frh_mm", "rrh_mm", "accel_vertical_g")}
            out["downforce_time_domain_n"] = self.trace["downforce_n"]
        else:
            g = self.car.speeds_m_s
            out |= {"frh_mm": np.interp(v, g, self.qs_heights_mm[0]), "rrh_mm": np.interp(v, g, self.qs_heights_mm[1]),
                    "accel_vertical_g": np.zeros_like(v)}
        return out

    @property
    def time_lost_s(self) -> float:
        return self.lap.lap_time_s - self.quasi_static.lap_time_s


def _driven(t: np.ndarray, v: np.ndarray) -> inputs.SpeedTrace:
    """The lap's speed as a driver applies it: the point mass switches from full throttle to full
    braking within one step, a driver over about PEDAL_S; a moving average over PEDAL_S (on a
    10 ms grid, around the closed lap) ramps the acceleration instead of stepping it, which would
    strike the pitch mode like a kerb."""
    tt = np.arange(0.0, t[-1], 0.01)
    vv = np.interp(tt, t, v)
    n = max(1, int(round(PEDAL_S / 0.01)))
    vs = np.convolve(np.concatenate([vv[-n:], vv, vv[:n]]), np.ones(n) / n, mode="same")[n:-n]
    return inputs.SpeedTrace(np.append(tt, t[-1]), np.append(vs, vs[0]))


def _time_domain(setup, res: lapmod.LapResult, car: lapmod.LapCar, maps, seeds):
    """The time-domain model along the lap's speed trace: downforce and drag factors per track
    point (mean over the roads), and the first road's channels by track point."""
    track = res.track
    t = np.append(res.time_s, res.lap_time_s)
    v = np.append(res.speed_m_s, res.speed_m_s[0])
    trace = _driven(t, v)
    seed_list = runs.road_seeds(setup, seeds)
    roads = [runs.road_spec(setup, k) for k in seed_list]
    b = aeromaps.batch([setup], maps)
    step = setup.integration.step_s
    drives = [inputs.drive(trace, road, setup.wheelbase_m, step, res.lap_time_s) for road in roads]
    members = (np.zeros(len(roads), np.int64), np.arange(len(roads)))
    sim = simulation.run(b, drives, setup.integration.output_step_s, runs=members)
    if not np.all(np.isfinite(sim.data)):
        raise ConvergenceError(f"{setup.name}: the time-domain run along the lap grows without bound "
                               "(look at the setup's stability, or run the lap with --no-time-domain)")
    dist = np.interp(sim.t_s, t, np.append(track.s_m, track.length_m))
    fz_qs, d_qs = (np.interp(sim.v_m_s, car.speeds_m_s, a) for a in (car.downforce_n, car.drag_n))
    n_avg = max(1, int(round(AVERAGE_S / (sim.t_s[1] - sim.t_s[0]))))
    kernel = np.ones(n_avg) / n_avg

    def smooth(x):
        return np.convolve(np.pad(x, (n_avg // 2, n_avg - 1 - n_avg // 2), mode="edge"), kernel, mode="valid")

    # what the tyres can do with the loads they really carry: the grip mu(N) N averaged over
    # the window and the roads (an oscillating load grips less than its mean: mu falls with load),
    # turned back into the steady downforce that would give the same grip
    m, mu0, k = car.mass_kg, car.mu, car.load_sensitivity
    n0 = m * lapmod.G
    load = sim["tyre_f"] + sim["tyre_r"]
    grip = smooth((mu0 * np.maximum(1.0 - k * (load / n0 - 1.0), lapmod.MU_FLOOR) * load).mean(axis=0))
    n_eff = _load_for_grip(grip, mu0, k, n0)
    fz_td = (sim["aero_f"] + sim["aero_r"]).mean(axis=0)
    d_td = sim["drag"].mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        ffac = np.where(fz_qs > 1.0, (n_eff - n0) / np.maximum(smooth(fz_qs), 1.0), 1.0)
        dfac = np.where(d_qs > 1.0, smooth(d_td) / np.maximum(smooth(d_qs), 1.0), 1.0)
    at = track.s_m
    chans = {"frh_mm": sim["frh"][0] / MM, "rrh_mm": sim["rrh"][0] / MM, "accel_vertical_g": sim["accel"][0],
             "downforce_n": fz_td, "drag_n": d_td}
    by_point = {k: np.interp(at, dist, x) for k, x in chans.items()}
    return np.interp(at, dist, ffac), np.interp(at, dist, dfac), by_point, (sim, dist)


def _load_for_grip(grip, mu0, k, n0):
    """The steady normal load N with mu0 (1 - k (N / n0 - 1)) N = grip (the smaller root)."""
    if k == 0:
        return grip / mu0
    a, b = k / n0, -(1.0 + k)
    disc = np.maximum(b * b - 4.0 * a * grip / mu0, 0.0)
    return (-b - np.sqrt(disc)) / (2.0 * a)


def _stretches(setup, sim, dist, road: int = 0) -> list:
    """Where the run on road ``road`` porpoises (sustained over the thresholds), by distance."""
    fs = 1.0 / float(sim.t_s[1] - sim.t_s[0])
    f = porpoising._band(sim["frh"][road] / MM, fs)
    r = porpoising._band(sim["rrh"][road] / MM, fs)
    pitch = porpoising._band(runs.rake_deg(sim, road, setup.wheelbase_m), fs)
    acc = sim["accel"][road]
    thr = porpoising.Thresholds.of(setup.porpoising)
    out = []
    for i0, i1 in porpoising.episodes(sim.t_s, f, r, pitch, np.abs(porpoising._band(acc, fs)), thr,
                                      speed_kph=sim.speed_kph):
        out.append(Porpoise(float(dist[i0]), float(dist[min(i1, dist.size - 1)]),
                            float(max(np.ptp(f[i0:i1]), np.ptp(r[i0:i1]))), float(np.abs(acc[i0:i1]).max())))
    return out


def lap_of(setup: HalfCarSetup, track: lapmod.Track, time_domain: bool = True, seeds: int | None = None,
           maps=None) -> LapOutcome:
    """The lap of ``setup`` on ``track``, with the time domain's aero (iterated) unless told not to."""
    car, heights = _lap_car_and_heights(setup, maps)
    base = lapmod.lap(track, car)
    if not time_domain:
        return LapOutcome(setup, base, base, 0, [], None, car, heights)
    res, prev, it, last = base, base.lap_time_s, 0, None
    for it in range(1, MAX_ITERATIONS + 1):
        ffac, dfac, by_point, (sim, dist) = _time_domain(setup, res, car, maps, seeds)
        if last is not None:  # half of the old and half of the new: the lap and the run feed each other
            ffac, dfac = 0.5 * (ffac + last[0]), 0.5 * (dfac + last[1])
        last = (ffac, dfac)
        res = lapmod.lap(track, car, ffac, dfac)
        if abs(res.lap_time_s - prev) < CONVERGED_S:
            break
        prev = res.lap_time_s
    stretches = _stretches(setup, sim, dist)
    contacts = _contacts(sim["plank"][0] > 0, dist)
    if not stretches and not any(_stretches(setup, sim, dist, k) for k in range(1, sim.data.shape[0])):
        # no road porpoises: what the time domain's aero moved is the rough road's load noise
        # (a few milliseconds either way), not porpoising's cost; the lap is the quasi-static one
        return LapOutcome(setup, base, base, it, [], by_point, car, heights, contacts)
    return LapOutcome(setup, base, res, it, stretches, by_point, car, heights, contacts)


def _contacts(touch: np.ndarray, dist: np.ndarray) -> list[tuple[float, float]]:
    """The stretches (start, end) [m] where ``touch`` holds, by distance."""
    edges = np.diff(np.concatenate([[0], touch.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(dist[a]), float(dist[b])) for a, b in zip(starts, ends)]
