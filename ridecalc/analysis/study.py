"""Design studies: any numeric keys of a setup varied together, every point judged by the sweep's
rule (:func:`ridecalc.analysis.ride_height_sweep.evaluate`), and which key moves the onset and the
downforce most.

A factor is ``KEY=START:STOP:STEP`` (inclusive) or ``KEY=a,b,c`` (a catalogue), KEY dotted as in
the YAML (``suspension.rear.spring_n_per_mm``; list items by index); ``KEY=LO:HI`` (any value in
between) is for sampled designs and the optimiser. The design is the full grid of the factors, or
``samples`` points of a Latin hypercube or of uniform random draws: a stepped or listed factor
draws among its values (a 304.7 N/mm spring cannot be bought), a ``LO:HI`` one anywhere in it. Every point is validated like a file before any
work. The aero maps (``aero.czs``, ``aero.cds``, ``aero.balance``, a wing's coefficients, ``aero.fit``)
cannot vary: a batch shares one set of maps; a wing's angle (``aero.wings.N.angle_deg``) and the
maps' correlation can, each setup's own offset and scale.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import numpy as np

from ridecalc.analysis import ride_height_sweep as sweepmod
from ridecalc.analysis import setups
from ridecalc.errors import InputError
from ridecalc.input import keys as keymod
from ridecalc.input.config import HalfCarSetup

MAP_KEYS = ("aero.czs", "aero.cds", "aero.balance", "aero.axles", "aero.aer", "aero.wings", "aero.fit", "aero.rbf")
ADJUSTER = re.compile(r"^aero\.wings\.\d+\.angle_deg$")  # a wing's angle: a per-setup offset (Eq. 3), not a map


def is_map_key(key: str) -> bool:
    """A key of the aero maps themselves (shared by a batch), not a wing's angle or the correlation."""
    return not ADJUSTER.match(key) and any(key == m or key.startswith(m + ".") for m in MAP_KEYS)
MAX_POINTS = 100_000


@dataclass(frozen=True)
class Factor:
    key: str
    values: tuple[float, ...]     # the grid's values (START:STOP:STEP expanded, or the list); LO, HI if continuous
    listed: bool                  # given as a list (a catalogue)
    continuous: bool = False      # LO:HI: any value in the range (sampled designs and the optimiser only)

    @property
    def low(self) -> float:
        return min(self.values)

    @property
    def high(self) -> float:
        return max(self.values)


def parse_vary(text: str) -> Factor:
    key, eq, spec = text.partition("=")
    key = key.strip()
    if not eq or not key or not spec.strip():
        raise InputError(f"--vary {text!r}: expected KEY=START:STOP:STEP, KEY=LO:HI or KEY=a,b,c")
    try:
        if ":" in spec:
            return _ranged(key, [float(x) for x in spec.split(":")], f"--vary {text!r}")
        vals = tuple(float(x) for x in spec.split(","))
        if not np.isfinite(vals).all():
            raise ValueError
        return Factor(key, vals, True)
    except InputError:
        raise
    except ValueError:
        raise InputError(f"--vary {text!r}: expected KEY=START:STOP:STEP (STEP > 0, STOP >= START), KEY=LO:HI "
                         "(HI > LO) or KEY=a,b,c with finite numbers") from None


def _ranged(key: str, nums: list[float], where: str) -> Factor:
    """``START:STOP:STEP`` (its values) or ``LO:HI`` (continuous); ValueError when malformed."""
    if len(nums) == 2:
        lo, hi = nums
        if not (np.isfinite([lo, hi]).all() and hi > lo):
            raise ValueError
        return Factor(key, (float(lo), float(hi)), False, continuous=True)
    start, stop, step = nums  # a ValueError for any other count
    if not (np.isfinite([start, stop, step]).all() and step > 0 and stop >= start):
        raise ValueError
    count = (stop - start) / step
    if not np.isfinite(count) or count + 1 > MAX_POINTS:
        raise InputError(f"{where}: {'too many' if not np.isfinite(count) else f'{count + 1:.0f}'} "
                         f"values, more than a study's {MAX_POINTS} points: take a larger STEP")
    n = int(np.floor(count + 1e-9)) + 1
    return Factor(key, tuple(float(v) for v in start + step * np.arange(n)), False)


def factors_from(vary) -> list[Factor]:
    """The factors of ``vary``: strings ``KEY=...`` as on the command line, or a mapping ``{key:
    [a, b, c] | (lo, hi) | (lo, hi, step) | "A:B:S"}`` (a list is a catalogue, a tuple a range)."""
    if isinstance(vary, str):
        vary = [vary]
    if isinstance(vary, dict):
        out = []
        for key, spec in vary.items():
            where = f"vary[{key!r}]"
            if isinstance(spec, str):
                out.append(parse_vary(f"{key}={spec}"))
                continue
            try:
                if isinstance(spec, tuple):
                    out.append(_ranged(str(key), [float(x) for x in spec], where))
                elif isinstance(spec, (list, np.ndarray, range)) and len(spec):
                    vals = tuple(float(x) for x in spec)
                    if not np.isfinite(vals).all():
                        raise ValueError
                    out.append(Factor(str(key), vals, True))
                else:
                    raise ValueError
            except (TypeError, ValueError):
                raise InputError(f"{where} = {spec!r}: expected a list of values, (lo, hi), (lo, hi, step) or "
                                 "'START:STOP:STEP' with finite numbers") from None
        return out
    try:
        return [parse_vary(v) for v in vary]
    except AttributeError:
        raise InputError(f"vary: expected strings 'KEY=A:B:S' or a mapping {{key: values}}, not {vary!r}") from None


def check_keys(base: HalfCarSetup, factors: list[Factor], time_domain: bool) -> None:
    """Every key exists in the setup (or its car) and is a number; none is a map or, with the time
    domain, the wheelbase (a time-domain batch shares one road)."""
    data = base.model_dump()
    if len({f.key for f in factors}) != len(factors):
        raise InputError("--vary: each key once")
    for f in factors:
        if is_map_key(f.key):
            raise InputError(f"--vary {f.key}: the aero maps cannot vary in a study (a batch shares one set of maps)")
        if f.key == "wheelbase_m" and time_domain:
            raise InputError("--vary wheelbase_m: a time-domain batch shares one road and so one wheelbase; "
                             "add --no-time-domain")
        keymod.number_at(data, f.key, f"--vary {f.key}")


def point_setup(base: HalfCarSetup, keys: list[str], values, name: str, checked: bool = False,
                said: str = "--vary at") -> HalfCarSetup:
    """The base with ``keys`` set to ``values`` (:func:`ridecalc.analysis.setups.with_values`)."""
    return setups.with_values(base, dict(zip(keys, values)), name, said=said, checked=checked)


def design(factors: list[Factor], samples: int | None = None, kind: str = "grid", seed: int = 0) -> np.ndarray:
    """The points (P, F): the full grid, or ``samples`` of a Latin hypercube / random design."""
    if samples is None:
        loose = [f.key for f in factors if f.continuous]
        if loose:
            raise InputError(f"--vary {loose[0]}: LO:HI has no grid; give START:STOP:STEP, or --samples N")
        n = math.prod(len(f.values) for f in factors)  # Python's integers: no wrap-around past 2**63
        if n > MAX_POINTS:
            raise InputError(f"--vary: the full grid has {n} points, more than {MAX_POINTS}: take larger steps "
                             "or --samples N")
        return np.array(list(itertools.product(*[f.values for f in factors])), float)
    if not 1 <= samples <= MAX_POINTS:
        raise InputError(f"--samples {samples}: expected 1 to {MAX_POINTS}")
    if kind == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(factors), seed=seed).random(samples)
    else:
        u = np.random.default_rng(seed).random((samples, len(factors)))
    cols = []
    for j, f in enumerate(factors):
        if f.continuous:
            cols.append(f.low + u[:, j] * (f.high - f.low))
        else:  # a step's or a catalogue's values: each drawn with the same chance
            idx = np.minimum((u[:, j] * len(f.values)).astype(int), len(f.values) - 1)
            cols.append(np.asarray(f.values)[idx])
    return np.column_stack(cols)


def validate(base: HalfCarSetup, factors: list[Factor], points: np.ndarray) -> None:
    """Every point validated like a file (the first bad one named), before any work; the setups
    are built again, per chunk, where they run."""
    keys = [f.key for f in factors]
    for i, row in enumerate(points):
        point_setup(base, keys, row, f"{base.name} [{i}]")


class PointSetups:
    """A study's setups, built when asked for (a slice stays lazy and pickles small): a chunk's
    setups exist while it runs, not the whole study's (27 KB each in memory)."""

    def __init__(self, base: HalfCarSetup, keys: list[str], points: np.ndarray, start: int = 0):
        self.base, self.keys, self.points, self.start = base, list(keys), np.asarray(points, float), start

    def __len__(self) -> int:
        return self.points.shape[0]

    def __getitem__(self, i):
        if isinstance(i, slice):
            lo, hi, step = i.indices(len(self))
            if step != 1:
                raise ValueError("a study's setups slice with step 1")
            return PointSetups(self.base, self.keys, self.points[lo:hi], self.start + lo)
        i = range(len(self))[i]
        return point_setup(self.base, self.keys, self.points[i], f"{self.base.name} [{self.start + i}]", checked=True)

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def static_heights(self) -> tuple[np.ndarray, np.ndarray]:
        """Static FRH and RRH of every point [mm], without building the setups."""
        out = []
        for axle in ("front", "rear"):
            key = f"static_ride_height_mm.{axle}"
            here = getattr(self.base.static_ride_height_mm, axle)
            out.append(self.points[:, self.keys.index(key)] if key in self.keys else np.full(len(self), float(here)))
        return out[0], out[1]


def run(base: HalfCarSetup, factors: list[Factor], points: np.ndarray, rule, *, progress=None, engine=None,
        chunk_size: int | None = None, validated: bool = False, candidates: int = 0):
    """Every point of the design through the sweep's evaluation under ``rule``; the result carries
    the keys and values (``varied_keys``, ``varied``) and the sensitivity (``sensitivity``)."""
    keys = [f.key for f in factors]
    if not validated:
        validate(base, factors, points)
    setups = PointSetups(base, keys, points)
    data = base.model_dump()
    here = np.array([keymod.get(data, k) for k in keys], float)
    span = np.array([max(f.high - f.low, 1e-12) for f in factors])
    base_index = int(np.argmin((((points - here) / span) ** 2).sum(axis=1)))  # the point nearest the base
    res = sweepmod.evaluate(base, setups, base_index, rule, progress=progress, engine=engine,
                            chunk_size=chunk_size or sweepmod.STABILITY_CHUNK, candidates=candidates)
    res.varied_keys = keys
    res.varied = points
    res.base_exact = bool(np.array_equal(points[base_index], here))
    res.sensitivity = sensitivity(res)
    return res


SENSITIVITY_BINS = 5  # a key with more values than this is read in this many equal-count groups


@dataclass(frozen=True)
class Sensitivity:
    """How much one figure moves over one key's range: the figure's mean at each of the key's
    values (or groups of values), averaged over the other keys, and where it is highest."""

    figure: str           # onset_kph (capped at the analysed range) or downforce_n (at the decision speed)
    key: str
    spread: float         # highest mean minus lowest
    highest_at: float     # the key's value (a group's middle) with the highest mean
    end_to_end: float     # the mean at the key's highest values minus at its lowest (the trend's sign)


def sensitivity(res) -> list[Sensitivity]:
    """Each varied key's effect on the onset and on the downforce at the decision speed, as the
    spread of the figure's mean over the key's values: a peak (a mass damper's tuning) reads as
    a peak, not as the slope of a line drawn through it."""
    x = np.asarray(res.varied, float)
    if x.shape[0] < 3:
        return []
    reach = res.reach_kph
    k = res.ref_kph.index(res.decision_kph)
    out = []
    for figure, y in (("onset_kph", np.minimum(np.nan_to_num(res.onset_kph, nan=reach), reach)),
                      ("downforce_n", res.downforce_n[:, k])):
        for j, key in enumerate(res.varied_keys):
            values = np.unique(x[:, j])
            if values.size < 2:
                continue
            if values.size <= SENSITIVITY_BINS:
                groups = [x[:, j] == v for v in values]
                middles = values
            else:  # equal-count groups along the key
                order = np.argsort(x[:, j], kind="stable")
                parts = np.array_split(order, SENSITIVITY_BINS)
                groups = [np.isin(np.arange(x.shape[0]), p) for p in parts]
                middles = np.array([float(np.median(x[p, j])) for p in parts])
            means = np.array([float(np.mean(y[g])) for g in groups])
            top = int(np.argmax(means))
            out.append(Sensitivity(figure, str(key), float(means.max() - means.min()), float(middles[top]),
                                   float(means[-1] - means[0])))
    return out
