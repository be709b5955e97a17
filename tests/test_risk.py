"""The probability of porpoising: the ``uncertainty:`` section, ``ridecalc risk`` and its API."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.cli import app

runner = CliRunner()
S2 = CONFIGS / "setup2_porpoising.yaml"


def _setup(tmp_path, body: str, name: str = "u.yaml"):
    p = tmp_path / name
    p.write_text(f"car: {S2}\nuncertainty:\n{body}\n")
    return p


@pytest.mark.parametrize("body, said", [
    ("  suspension.front.sprin_n_per_mm: {sd: 3}", "uncertainty.suspension.front.sprin_n_per_mm: no such key"),
    ("  name: {sd: 1}", "uncertainty.name: not a number"),
    ("  static_ride_height_mm.front: {tolerance: -0.5}", "uncertainty.static_ride_height_mm.front.tolerance"),
    ("  static_ride_height_mm.front: {sd: 0}", "uncertainty.static_ride_height_mm.front.sd"),
    ("  static_ride_height_mm.front: {sd: 1, tolerance: 0.5}", "exactly one of sd, sd_pct, tolerance"),
    ("  groups: [{keys: [static_ride_height_mm.front, static_ride_height_mm.rear], covariance: [[1, 2], [2, 1]]}]",
     "not positive definite"),
    ("  groups: [{keys: [static_ride_height_mm.front, static_ride_height_mm.rear], covariance: [[1, 0.2], [0.1, 1]]}]",
     "not symmetric"),
    ("  static_ride_height_mm.front: {sd: 1}\n  groups: [{keys: [static_ride_height_mm.front, "
     "static_ride_height_mm.rear], covariance: [[1, 0.2], [0.2, 1]]}]", "named more than once: static_ride_height_mm.front"),
])
def test_bad_uncertainty_is_one_line_exit_2(tmp_path, body, said):
    r = runner.invoke(app, ["check", str(_setup(tmp_path, body))])
    assert r.exit_code == 2, r.output
    assert said in r.stderr and "Traceback" not in r.stderr


def test_check_shows_the_distributions(tmp_path):
    p = _setup(tmp_path, "  static_ride_height_mm.front: {tolerance: 0.5}\n  suspension.rear.spring_n_per_mm: {sd_pct: 3}")
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 0, r.output
    assert "uniform 14 +- 0.5" in r.stdout and "normal 500, sd 15 (3 %)" in r.stdout


# --- the analysis ---------------------------------------------------------------------------------
FRONT = "static_ride_height_mm.front"


@pytest.fixture(scope="module")
def uncertain(tmp_path_factory):
    """#2 with the crew's +-0.5 mm on both static heights and a 3 % front spring."""
    from ridecalc.analysis import setups

    p = _setup(tmp_path_factory.mktemp("risk"), f"  {FRONT}: {{tolerance: 0.5}}\n"
               "  static_ride_height_mm.rear: {tolerance: 0.5}\n  suspension.front.spring_n_per_mm: {sd_pct: 3}")
    return setups.load_setup(p)


@pytest.fixture(scope="module")
def one_normal(tmp_path_factory):
    from ridecalc.analysis import setups

    return setups.load_setup(_setup(tmp_path_factory.mktemp("risk1"), f"  {FRONT}: {{sd: 0.3}}"))


def test_deterministic_per_seed(uncertain):
    from ridecalc.analysis import risk
    from ridecalc.input.rule import Rule

    rule = Rule().of(uncertain)
    a = risk.analyse(uncertain, rule, samples=32, seed=3)
    b = risk.analyse(uncertain, rule, samples=32, seed=3)
    c = risk.analyse(uncertain, rule, samples=32, seed=4, indices=False)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.onset_kph, b.onset_kph)
    assert np.array_equal(a.sobol_first, b.sobol_first) and a.probability == b.probability
    assert not np.array_equal(a.values, c.values)
    # within the spread: heights within +-0.5 mm, the spring about its 700 N/mm
    assert np.abs(a.values[:, 0] - 14.0).max() <= 0.5 and np.abs(a.values[:, 1] - 35.0).max() <= 0.5
    assert 600 < a.values[:, 2].min() and a.values[:, 2].max() < 800
    # #2 porpoises at 249 kph whatever the crew does: certain to fail 300 kph
    assert a.probability == 1.0 and a.ci95[1] == 1.0 and a.ci95[0] > 0.85
    assert 240 < a.quantiles_kph[5] < a.quantiles_kph[50] < a.quantiles_kph[95] < 260
    # the front height drives the onset (both orders), the spring least
    assert a.sobol_total.argmax() == 0 and a.sobol_first[0] > 0.5


def test_against_the_delta_method(one_normal):
    """One normal input on which the onset is close to linear: P = Phi((clear - onset0) / (|slope| sd))."""
    from scipy.stats import norm

    from ridecalc.analysis import risk
    from ridecalc.input.rule import Rule

    rule = Rule(top_speed_kph=240, margin_kph=10).of(one_normal)
    design = risk.Design(one_normal)
    h = 0.1
    o = risk.Onsets(one_normal, design, rule)(np.array([[14.0 - h], [14.0], [14.0 + h]]))
    slope = (o[2] - o[0]) / (2 * h)
    expected = norm.cdf((rule.clear_kph - o[1]) / (abs(slope) * 0.3))
    r = risk.analyse(one_normal, rule, samples=256, seed=0, indices=False)
    mc_error = np.sqrt(expected * (1 - expected) / r.samples)
    assert 0.2 < expected < 0.95
    assert abs(r.probability - expected) < 3 * mc_error, (r.probability, expected)
    assert r.ci95[0] < expected < r.ci95[1]
    assert abs(r.quantiles_kph[50] - o[1]) < 0.5


def test_against_plain_monte_carlo(one_normal):
    """The QMC estimate within the error of plain Monte Carlo with 10x the samples."""
    from ridecalc.analysis import risk
    from ridecalc.input.rule import Rule

    rule = Rule(top_speed_kph=240, margin_kph=10).of(one_normal)
    r = risk.analyse(one_normal, rule, samples=64, seed=1, indices=False)
    draws = np.random.default_rng(7).normal(14.0, 0.3, size=(640, 1))
    onset = risk.Onsets(one_normal, risk.Design(one_normal), rule)(draws)
    p_mc = float((np.nan_to_num(onset, nan=np.inf) < rule.clear_kph).mean())
    err = np.sqrt(p_mc * (1 - p_mc) * (1 / 64 + 1 / 640))
    assert abs(r.probability - p_mc) < 3 * err, (r.probability, p_mc)
    assert abs(np.median(onset) - r.quantiles_kph[50]) < 0.5


def test_a_spread_the_car_cannot_take_names_the_key(tmp_path):
    from ridecalc.analysis import risk, setups
    from ridecalc.errors import InputError
    from ridecalc.input.rule import Rule

    s = setups.load_setup(_setup(tmp_path, f"  {FRONT}: {{sd: 30}}"))
    with pytest.raises(InputError, match=f"uncertainty.{FRONT}: a sample reaches"):
        risk.analyse(s, Rule().of(s), samples=16)
    with pytest.raises(InputError, match="--samples 0: expected a whole number >= 1 and <= 100000"):
        risk.analyse(s, Rule().of(s), samples=0)


# --- the command and the API ----------------------------------------------------------------------
UNCERTAIN = str(CONFIGS / "setup2_uncertain.yaml")


@pytest.mark.parametrize("args, said", [
    ([str(S2)], "no uncertainty: section"),
    ([UNCERTAIN, "--samples", "0"], "--samples 0: expected a whole number >= 1 and <= 100000"),
    ([UNCERTAIN, "--samples", "100001"], "--samples 100001: expected a whole number >= 1 and <= 100000"),
    ([UNCERTAIN, "--seed", "-1"], "--seed -1: expected a whole number >= 0"),
    ([UNCERTAIN, "--margin-kph", "900"], "--margin-kph 900"),
])
def test_risk_bad_input_is_one_line_exit_2(args, said):
    r = runner.invoke(app, ["risk", *args])
    assert r.exit_code == 2, r.output
    assert said in r.stderr and r.stderr.count("\n") == 1 and r.stdout == ""


def test_risk_bad_key_names_it(tmp_path):
    r = runner.invoke(app, ["risk", str(_setup(tmp_path, "  suspension.rear.spring_n_per_m: {sd_pct: 3}"))])
    assert r.exit_code == 2 and "uncertainty.suspension.rear.spring_n_per_m: no such key" in r.stderr


def test_risk_json_carries_every_sample_and_the_answer_comes_first(tmp_path):
    import json

    out = tmp_path / "risk.json"
    r = runner.invoke(app, ["risk", UNCERTAIN, "--samples", "24", "--seed", "2", "-o", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert len(doc["rows"]) == 24 and [row["sample"] for row in doc["rows"]] == list(range(24))
    keys = ["static_ride_height_mm.front", "static_ride_height_mm.rear", "suspension.front.spring_n_per_mm",
            "suspension.rear.spring_n_per_mm"]
    assert all(k in doc["rows"][0] for k in [*keys, "onset_kph", "below_clear"])
    sm = doc["summary"]
    assert sm["probability"] == 1.0 and sm["samples"] == 24 and sm["seed"] == 2 and sm["clear_kph"] == 300
    assert set(sm["sobol"]) == set(keys) and set(sm["quantiles_kph"]) == {"q05", "q50", "q95"}
    t = runner.invoke(app, ["risk", UNCERTAIN, "--samples", "24", "--seed", "2"])
    assert t.exit_code == 0
    first = t.stdout.splitlines()[1]
    assert first.startswith("probability of a porpoising onset below 300 kph") and "95 % interval" in first
    assert "(10 of 24 rows shown" in t.stdout


def test_risk_api_matches_the_command(tmp_path):
    import ridecalc

    r = ridecalc.risk(UNCERTAIN, samples=16, seed=2, margin_kph=-40)
    assert r.summary["clear_kph"] == 250 and len(r.onset_kph) == 16 and r.kind == "risk"
    assert 0 < r.summary["probability"] < 1  # #2's onset straddles 250 kph
    assert r.data.samples == 16 and r.column("below_clear").dtype == bool
    png = r.plot(tmp_path / "risk.png")
    assert png.stat().st_size > 10_000


# --- the rule's max_risk ----------------------------------------------------------------------------
# #2's own onset (249 kph) clears 248 kph, but over the crew's and the springs' spread it does not, 30 % of the time
NEAR = dict(top_speed_kph=240, margin_kph=8, rh_tolerance_mm=0, scenarios=False, time_domain=False)


def test_max_risk_bounds_the_verdict():
    import ridecalc

    v = ridecalc.judge(UNCERTAIN, max_risk=0.05, **NEAR)
    assert not v.holds and v.why.startswith("risk 30.1 % (95 % interval") and "more than the max risk 5 %" in v.why
    assert ridecalc.judge(UNCERTAIN, max_risk=0.9, **NEAR).holds
    assert ridecalc.judge(UNCERTAIN, **NEAR).holds                     # off: the rule as it always was
    assert ridecalc.judge(str(S2), max_risk=0.05, **NEAR).holds        # no uncertainty: section: the same


def test_max_risk_option_is_bounded():
    r = runner.invoke(app, ["sweep", UNCERTAIN, "--max-risk", "1.5", "--no-time-domain"])
    assert r.exit_code == 2 and "--max-risk 1.5: expected a number >= 0 and <= 1" in r.stderr
    r = runner.invoke(app, ["optimise", UNCERTAIN, "--vary", "static_ride_height_mm.front=12:16", "--max-risk", "-0.1"])
    assert r.exit_code == 2 and "--max-risk -0.1: expected a number >= 0 and <= 1" in r.stderr


def test_sweep_says_its_max_risk():
    r = runner.invoke(app, ["sweep", UNCERTAIN, "--no-time-domain", "--max-risk", "0.05", "--front", "8:8:2",
                            "--rear", "12:12:4"])
    assert r.exit_code == 0, r.output
    text = " ".join(r.stdout.split())
    assert "recommended: point 0: static FRH 22 mm, RRH 47 mm" in text
    assert "a risk of an onset below 300 kph over it of at most 5 %" in text
