"""``ridecalc optimise``: against brute force (the exhaustive grid and a same-budget Latin
hypercube), the rule as constraints, catalogue values only, determinism, the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from conftest import CONFIGS
from typer.testing import CliRunner

import ridecalc
from ridecalc.analysis import optimiser, study
from ridecalc.cli import app
from ridecalc.input.rule import Rule

SETUP2 = CONFIGS / "setup2_porpoising.yaml"
HEIGHTS = {"static_ride_height_mm.front": (12, 26, 1), "static_ride_height_mm.rear": (33, 55, 1)}
FOUR = HEIGHTS | {"suspension.rear.spring_n_per_mm": (300, 800, 25), "suspension.front.spring_n_per_mm": (500, 1000, 25)}


@pytest.fixture(scope="module")
def setup2():
    return ridecalc.load_setup(SETUP2)


@pytest.fixture(scope="module")
def two_keys(setup2):
    return ridecalc.optimise(setup2, HEIGHTS, budget=150, seed=0, time_domain=False)


def test_two_keys_find_the_exhaustive_grids_pick(setup2, two_keys):
    """Static FRH x RRH of #2 in 1 mm steps: the sweep's grid (every point, the same rule) and the
    optimiser pick the same point, the optimiser in far fewer evaluations."""
    grid = ridecalc.sweep(setup2, front_mm=(12, 26, 1), rear_mm=(33, 55, 1), absolute=True, time_domain=False).data
    o = two_keys.data
    assert grid.best >= 0 and o.best >= 0
    assert tuple(o.values(o.best)) == (grid.frh_mm[grid.best], grid.rrh_mm[grid.best])
    k = grid.ref_kph.index(grid.decision_kph)
    assert two_keys.summary["best"]["downforce_n"] == pytest.approx(grid.downforce_n[grid.best, k], rel=1e-12)
    assert o.evaluations < grid.frh_mm.size / 2          # 15 x 23 = 345 points
    # the rule holds at the pick: margin, balance, floor
    res = o.final
    assert res.eligible[o.best] and np.nan_to_num(res.onset_kph[o.best], nan=np.inf) >= res.top_kph + res.margin_kph
    assert np.abs(res.balance_shift_pct[o.best]).max() <= res.tolerance_pct
    # what binds: a step to more downforce breaks a constraint, and is named with its reason
    assert o.binding and all(b[0] in ("margin", "balance", "clearance", "tolerance", "solve") for b in o.binding)
    assert any("porpoises" in b[3] or "onset" in b[3] or "balance" in b[3] for b in o.binding)


def test_four_keys_beat_a_same_budget_latin_hypercube(setup2):
    budget = 240
    lhs = ridecalc.sweep(setup2, vary=FOUR, samples=budget, design="lhs", design_seed=1, time_domain=False).data
    k = lhs.ref_kph.index(lhs.decision_kph)
    best_lhs = lhs.downforce_n[lhs.best, k] if lhs.best >= 0 else -np.inf
    r = ridecalc.optimise(setup2, FOUR, budget=budget, seed=1, time_domain=False)
    assert r.data.best >= 0 and r.data.evaluations <= budget
    assert r.summary["best"]["downforce_n"] > best_lhs


def test_only_catalogue_values_are_evaluated_and_the_seed_repeats(setup2):
    cat = [450.0, 500.0, 575.0, 650.0]
    vary = {"static_ride_height_mm.front": (14, 24, 2), "suspension.rear.spring_n_per_mm": cat}
    a = ridecalc.optimise(setup2, vary, budget=60, seed=7, time_domain=False).data
    b = ridecalc.optimise(setup2, vary, budget=60, seed=7, time_domain=False).data
    assert [(g.evaluations, g.best, g.feasible_share) for g in a.history] == \
        [(g.evaluations, g.best, g.feasible_share) for g in b.history]
    assert a.best == b.best and np.array_equal(a.final.varied, b.final.varied)
    # every point the search evaluated is on the catalogue and on the 2 mm steps
    search_points = a.final.varied[1:]
    assert set(search_points[:, 1]) <= set(cat) and set(search_points[:, 0]) <= {14.0, 16.0, 18.0, 20.0, 22.0, 24.0}
    assert a.evaluations <= 6 * 4 and a.proposed >= a.evaluations


def test_violations_are_numbers_never_nan():
    """The search's constraints: 0 where met, how far it misses where not; a point without an
    equilibrium violates only the solve's constraint (its figures are not used)."""
    s = optimiser.Search.__new__(optimiser.Search)
    s.rule = Rule(top_speed_kph=290, margin_kph=10, balance_tolerance_pct=1, min_clearance_mm=0, rh_tolerance_mm=1)
    s.speeds = np.array([0.0, 320.0])
    fig = np.array([[9000, np.nan, 0.5, 8.0, 1, np.nan],     # no onset up to 320: meets the margin
                    [9000, 295.0, 0.5, 8.0, 1, np.nan],      # 5 kph short
                    [9000, 310.0, 1.3, 8.0, 1, np.nan],      # balance 0.3 over
                    [9000, 310.0, 0.5, -np.inf, 1, np.nan],  # plank contact
                    [np.nan, np.nan, np.nan, np.nan, 0, np.nan]])
    g = s.violations(fig)
    assert np.isfinite(g).all()
    np.testing.assert_allclose(g, [[0, 0, 0, 0], [5, 0, 0, 0], [0, 0.3, 0, 0], [0, 0, 10, 0], [0, 0, 0, 1]])


def test_laptime_objective_and_time_domain_finalists(setup2):
    """The lap-time objective over two keys with the time domain on the finalists: the pick holds on
    every road and scenario (the sweep's candidate checks), and its lap is no worse than the base's."""
    r = ridecalc.optimise(setup2, {"static_ride_height_mm.front": (14, 22, 2), "static_ride_height_mm.rear": (35, 51, 4)},
                          objective="laptime", budget=40, seed=0)
    o = r.data
    assert o.best >= 0 and o.final.td[o.best] is not None
    assert o.final.checked[-1] == (o.best, True, "")
    base_lap, best_lap = o.final.laps_s
    assert r.summary["best"]["lap_time_s"] == best_lap
    assert set(o.final.scenario_onsets[o.best]) == {"full_fuel", "empty_fuel", "worn_plank"}
    # the base does not hold the rule (it porpoises from 249 kph); the pick does
    assert not o.final.eligible[0] and np.isfinite(best_lap) and np.isfinite(base_lap)


runner = CliRunner()


def test_cli_writes_a_setup_of_changes_that_reproduces_the_pick(tmp_path, two_keys):
    out, pic = tmp_path / "best.yaml", tmp_path / "conv.png"
    res = runner.invoke(app, ["optimise", str(SETUP2), "--vary", "static_ride_height_mm.front=12:26:1",
                              "--vary", "static_ride_height_mm.rear=33:55:1", "--budget", "150", "--seed", "0",
                              "--no-time-domain", "-o", str(out), "--plot", str(pic), "-f", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["summary"]["best"] == two_keys.summary["best"]   # the command line is the API
    assert [r["key"] for r in doc["rows"]] == list(HEIGHTS)
    written = yaml.safe_load(out.read_text())
    assert set(written) == {"car", "name", "static_ride_height_mm"}   # only what changed
    again = ridecalc.load_setup(out)
    d = two_keys.data
    assert (again.static_ride_height_mm.front, again.static_ride_height_mm.rear) == tuple(d.values(d.best))
    k = ridecalc.solve(again, speeds_kph=[d.final.decision_kph])
    assert float(k.downforce_n[0]) == pytest.approx(doc["summary"]["best"]["downforce_n"], rel=1e-9)
    assert pic.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_convergence_picture_has_its_elements(two_keys, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    from ridecalc.output import plots

    seen = {}
    real = plots._save

    def keep(fig, path):
        seen["fig"] = fig
        real(fig, path)

    monkeypatch.setattr(plots, "_save", keep)
    two_keys.plot(tmp_path / "c.png")
    a, b = seen["fig"].axes
    assert a.get_xlabel() == "points evaluated" and "downforce" in a.get_ylabel()
    labels = [t.get_text() for t in a.get_legend().get_texts()]
    # the base porpoises from 249 kph: its line says it fails the rule
    assert labels == ["best feasible in the search (before the final checks)", "base setup (fails the rule)",
                      "pick (after the final checks)"]
    assert b.get_ylabel() == "feasible share [%]" and len(b.patches) == len(two_keys.data.history)
    plt.close("all")


@pytest.mark.parametrize("args, said", [
    (["--vary", "static_ride_height_mm.front=12:26:1", "--budget", "5"], "--budget 5"),
    (["--vary", "nope.key=1:2:1"], "no such key"),
    (["--vary", "static_ride_height_mm.front=12"], "one distinct value"),
    (["--vary", "static_ride_height_mm.front=12,12"], "one distinct value"),
    (["--vary", "static_ride_height_mm.front=-0.5:20"], "=-0.5: the car cannot take it"),
    (["--vary", "suspension.rear.spring_n_per_mm=-1000:2000"], "=-1000: the car cannot take it"),
    (["--vary", "top_speed_kph=200:300:10"], "not a setting of the car"),
    (["--vary", "road.roughness.scale=0.025,1"], "not a setting of the car"),
    (["--vary", "static_ride_height_mm.front=12:26:1", "--road-seed", "-1"], "--road-seed -1"),
    (["--vary", "aero.czs.file=1:2"], "maps cannot vary"),
    (["--vary", "static_ride_height_mm.front=12:26:1", "--objective", "speed"], "objective"),
    (["--vary", "static_ride_height_mm.front=12:26:1", "-o", str(SETUP2)], "input"),
    (["--vary", "static_ride_height_mm.front=12:26:1", "-o", "best.png"], "not .png"),
    (["--vary", "static_ride_height_mm.front=12:26:1", "-o", "a.yaml", "-o", "b.yml"], "one setup file at a time"),
])
def test_bad_options_are_one_line_and_exit_2(args, said):
    res = runner.invoke(app, ["optimise", str(SETUP2), *args])
    assert res.exit_code == 2, res.output
    assert said in res.output and "Traceback" not in res.output


def test_scenario_is_refused_with_the_reason():
    res = runner.invoke(app, ["--scenario", "full_fuel", "optimise", str(SETUP2), "--vary",
                              "static_ride_height_mm.front=12:26:1"])
    assert res.exit_code == 2 and "every scenario" in res.output


def test_api_lists_optimise():
    assert "optimise" in ridecalc.__all__ and "optimise" in dir(ridecalc)
    assert "budget" in ridecalc.optimise.__doc__ and study.factors_from({"a": (1, 2)})[0].continuous


def test_the_budget_bounds_the_points_and_the_api_checks_its_arguments(setup2):
    from ridecalc.errors import InputError

    eight = {"static_ride_height_mm.front": (12, 26, 1), "static_ride_height_mm.rear": (33, 55, 1),
             "suspension.rear.spring_n_per_mm": (300, 800, 25), "suspension.front.spring_n_per_mm": (500, 1000, 25),
             "suspension.front.bump_stop.gap_mm": (1, 6, 0.5), "suspension.rear.bump_stop.gap_mm": (2, 8, 0.5),
             "suspension.front.damper.bump_n_s_per_mm": (4, 12, 1), "suspension.rear.damper.bump_n_s_per_mm": (4, 12, 1)}
    r = ridecalc.optimise(setup2, eight, budget=20, time_domain=False)
    assert r.data.evaluations <= 20
    doc = r.summary
    assert ("best" in doc) and (doc["best"] is None) == (r.data.best < 0)
    for kwargs, said in (({"budget": "100"}, "--budget"), ({"seed": -1}, "--search-seed"), ({"seed": 1.5}, "--search-seed"),
                         ({"margin_kph": float("nan")}, "margin_kph"), ({"ref_speeds_kph": []}, "ref_speeds_kph"),
                         ({"top_speed_kph": -5}, "top_speed_kph"), ({"balance_tolerance_pct": -1}, "balance"),
                         ({"rh_tolerance_mm": -1}, "rh_tolerance_mm"), ({"budget": 20.5}, "--budget")):
        with pytest.raises(InputError, match=said):
            ridecalc.optimise(setup2, HEIGHTS, time_domain=False, **kwargs)


def test_the_report_says_when_the_base_fails_the_rule(two_keys):
    text = "\n".join(two_keys.notes)
    assert "the base setup fails the rule: porpoises from 249 kph" in text
