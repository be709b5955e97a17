"""The probability of porpoising: the linear onset over a setup's ``uncertainty:`` section.

Each uncertain key is a distribution about the setup's value (:mod:`ridecalc.input.uncertainty`):
a normal (``sd``, ``sd_pct``), a uniform (``tolerance``), or a correlated group of normals (its
covariance, through its Cholesky factor ``L``: ``x = mean + L z`` with ``z`` independent standard
normals). The samples are a scrambled, seeded Sobol sequence (``scipy.stats.qmc.Sobol``) mapped
through each distribution's inverse CDF (``ppf``); every sample is a setup
(:func:`ridecalc.analysis.setups.with_values`, validated as a file would be at the samples'
extremes once) and all of them go through the batched linear stability in one batch, to the
rule's top speed plus margin and a little past it (the *reach*).

Risk = P(onset < top speed + margin), the onset the earlier of flutter and static divergence; an
onset not found up to the reach counts as above it. Its 95 % interval is Wilson's on the sample
count (``scipy.stats.binomtest``), which treats the QMC points as independent draws: QMC's error
is smaller, so the interval is conservative. What drives the onset's variance: first-order and
total Sobol indices (``scipy.stats.sobol_indices``, Saltelli 2010) of the onset capped at the
reach, on their own Sobol design of ``n`` base points (``n (d + 2)`` setups, one batch per call);
for a correlated group they are the indices of its independent factors ``z`` in the group's key
order (the first key's own, each next key's part not explained by the ones before it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.stats import qmc

from ridecalc.analysis import aeromaps, runs, setups
from ridecalc.analysis.runs import stability_speeds
from ridecalc.errors import InputError
from ridecalc.input import uncertainty
from ridecalc.input.rule import Rule

MAX_SAMPLES = 100_000  # samples of one risk analysis (a 2-core machine: about a minute per 25,000)
MIN_SOBOL_BASE = 16    # the Sobol indices' base points, however few samples
QUANTILES = (5, 50, 95)
RULE_SAMPLES = 256     # the samples of a rule's max_risk check, per candidate (seed 0)


@dataclass
class RiskResult:
    """The onset's distribution over a setup's uncertainty under a rule (speeds in kph)."""

    name: str
    keys: list[str]
    inputs: list                 # ridecalc.input.uncertainty.Input, one per key
    values: np.ndarray           # (n, d) every sample's key values, in the keys' units
    onset_kph: np.ndarray        # (n,) linear onset (flutter or divergence); NaN: none up to the reach
    nominal_onset_kph: float     # the setup's own (NaN: none up to the reach)
    reach_kph: float             # the speed the analysis looked up to
    top_speed_kph: float
    margin_kph: float
    clear_kph: float             # the rule's top speed + margin
    probability: float           # P(onset < clear_kph)
    ci95: tuple[float, float]    # Wilson's 95 % interval on the sample count
    quantiles_kph: dict          # {5: .., 50: .., 95: ..}; inf: above the reach
    sobol_first: np.ndarray      # (d,) first-order indices of the onset capped at the reach (NaN: no spread)
    sobol_total: np.ndarray      # (d,)
    sobol_base: int              # the indices' base points (0: not computed)
    seed: int
    ci_method: str = "Wilson score interval on the sample count"

    @property
    def samples(self) -> int:
        return len(self.onset_kph)

    @property
    def below(self) -> np.ndarray:
        """Per sample: the onset comes before the rule's top speed + margin."""
        return np.nan_to_num(self.onset_kph, nan=np.inf) < self.clear_kph - 1e-9


class Design:
    """The distributions of a setup's uncertain keys, in the space scipy samples (each key's
    ``dists`` entry; a group's as independent standard normals) and mapped to key values."""

    def __init__(self, setup):
        self.inputs, covs = uncertainty.inputs(setup)
        self.keys = [u.key for u in self.inputs]
        self.nominal = np.array([u.value for u in self.inputs])
        self.dists = []
        for u in self.inputs:
            if u.group is not None:
                self.dists.append(stats.norm(0.0, 1.0))
            elif u.kind == "uniform":
                self.dists.append(stats.uniform(u.value - u.scale, 2 * u.scale))
            else:
                self.dists.append(stats.norm(u.value, u.scale))
        self.groups = []  # (columns, Cholesky factor) per group
        for g, cov in enumerate(covs):
            cols = [i for i, u in enumerate(self.inputs) if u.group == g]
            self.groups.append((cols, np.linalg.cholesky(np.asarray(cov, float))))

    def values(self, x: np.ndarray) -> np.ndarray:
        """Key values (n, d) of points ``x`` (d, n) of the distributions' space."""
        out = np.array(x, float).T
        for cols, chol in self.groups:
            out[:, cols] = self.nominal[cols] + out[:, cols] @ chol.T
        return out

    def sample(self, n: int, seed: int) -> np.ndarray:
        """``n`` points of a scrambled Sobol sequence (seeded) through the inverse CDFs, as key values (n, d)."""
        m = int(np.ceil(np.log2(max(n, 2))))
        u = qmc.Sobol(len(self.keys), scramble=True, rng=np.random.default_rng(seed)).random_base2(m)[:n]
        u = np.clip(u, 1e-12, 1 - 1e-12)
        return self.values(np.array([d.ppf(u[:, i]) for i, d in enumerate(self.dists)]))


def _checked_extremes(base, design: Design, values: np.ndarray) -> None:
    """Each key at its lowest and highest sample (the others at the setup's values), validated as
    a file would be: a spread that reaches a value the car cannot take is refused, naming the key."""
    for i, key in enumerate(design.keys):
        for v in (values[:, i].min(), values[:, i].max()):
            setups.with_values(base, {key: v}, said=f"uncertainty.{key}: a sample reaches", checked=False)


class Onsets:
    """The linear onset of the base setup with its uncertain keys at given values: one batch."""

    def __init__(self, base, design: Design, rule: Rule, maps=None):
        self.base, self.keys, self.rule = base, design.keys, rule
        self.speeds = stability_speeds(rule.top_speed_kph, rule.margin_kph)
        self.maps = aeromaps.load(base) if maps is None else maps

    @property
    def reach_kph(self) -> float:
        return float(self.speeds[-1])

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """Onsets [kph] (NaN: none up to the reach) of the setups at ``values`` (n, d)."""
        batch = [setups.with_values(self.base, dict(zip(self.keys, row)), checked=True) for row in values]
        st, _ = runs.stability_of(batch, self.speeds, self.maps, bottoming_ends=True)
        return np.fmin(st.onset_kph, st.divergence_kph)

    def capped(self, x: np.ndarray, design: Design) -> np.ndarray:
        """The onset capped at the reach at points ``x`` (d, n) of the distributions' space."""
        return np.fmin(self(design.values(x)), self.reach_kph)


def sobol_base(samples: int, d: int) -> int:
    """The Sobol indices' base points: the largest power of two whose ``n (d + 2)`` setups are no
    more than the risk's samples, at least :data:`MIN_SOBOL_BASE`."""
    n = 2 ** int(np.floor(np.log2(max(samples / (d + 2), 1))))
    return max(n, MIN_SOBOL_BASE)


def check_samples(samples) -> int:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 1 <= samples <= MAX_SAMPLES:
        raise InputError(f"--samples {samples}: expected a whole number >= 1 and <= {MAX_SAMPLES}")
    return int(samples)


def analyse(base, rule: Rule, *, samples: int = 1024, seed: int = 0, indices: bool = True, maps=None) -> RiskResult:
    """The onset's distribution over ``base``'s ``uncertainty:`` section under ``rule`` (resolved
    for ``base``): ``samples`` Sobol points (seeded by ``seed``), their probability of an onset
    below the rule's top speed + margin, its interval, the quantiles and (``indices``) the Sobol
    indices."""
    samples = check_samples(samples)
    design = Design(base)
    onsets = Onsets(base, design, rule, maps)
    values = design.sample(samples, seed)
    _checked_extremes(base, design, values)
    nominal_and_all = onsets(np.vstack([design.nominal[None, :], values]))
    onset = nominal_and_all[1:]
    first = total = np.full(len(design.keys), np.nan)
    n_base = 0
    if indices:
        n_base = sobol_base(samples, len(design.keys))
        first, total = _indices(base, design, onsets, n_base, seed)
    res = RiskResult(base.name, design.keys, design.inputs, values, onset, float(nominal_and_all[0]),
                     onsets.reach_kph, float(rule.top_speed_kph), float(rule.margin_kph), rule.clear_kph, 0.0,
                     (0.0, 1.0), {}, first, total, n_base, int(seed))
    k = int(res.below.sum())
    ci = stats.binomtest(k, samples).proportion_ci(confidence_level=0.95, method="wilson")
    res.probability, res.ci95 = k / samples, (float(ci.low), float(ci.high))
    above = np.nan_to_num(onset, nan=np.inf)
    res.quantiles_kph = {q: float(np.quantile(above, q / 100, method="inverted_cdf")) for q in QUANTILES}
    return res


def _indices(base, design: Design, onsets: Onsets, n_base: int, seed: int):
    """First-order and total Sobol indices of the capped onset; NaN where it does not vary."""
    def func(x):
        _checked_extremes(base, design, design.values(x))
        y = onsets.capped(x, design)
        return y[None, :]

    with np.errstate(divide="ignore", invalid="ignore"):
        r = stats.sobol_indices(func=func, n=n_base, dists=design.dists, rng=np.random.default_rng(seed + 1))
    first, total = np.atleast_1d(r.first_order).astype(float), np.atleast_1d(r.total_order).astype(float)
    if not np.isfinite(first).all() or not np.isfinite(total).all():
        return np.full(len(design.keys), np.nan), np.full(len(design.keys), np.nan)
    return first, total
