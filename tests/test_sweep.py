"""The sweep: per-point figures equal single runs; the recommendation obeys its rule; bad options."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.physics import car as carmod
from ridecalc.analysis import ride_height_sweep as sweep
from ridecalc.analysis import runs
from ridecalc.cli import app
from ridecalc.input.config import load_setup
from ridecalc.input.rule import Rule

S2 = CONFIGS / "setup2_porpoising.yaml"
runner = CliRunner()


@pytest.fixture(scope="module")
def small():
    base = load_setup(S2)
    grid = sweep.Grid(np.array([0.0, 5.0]), np.array([0.0, 10.0]))
    # no margin and no height tolerance: the rule as it was before they existed
    return base, sweep.run(base, grid, Rule(ref_speeds_kph=(150, 250), top_speed_kph=290, balance_tolerance_pct=1,
                                          margin_kph=0, rh_tolerance_mm=0))


def test_points_equal_single_runs(small):
    base, res = small
    i = 3  # +5 / +10: setup #3
    s3 = load_setup(CONFIGS / "setup3_raised_5_10.yaml")
    assert (res.frh_mm[i], res.rrh_mm[i]) == (19.0, 45.0)
    _, alone = runs.solve([s3], res.ref_kph)
    np.testing.assert_allclose(res.downforce_n[i], alone["aero_f"][0] + alone["aero_r"][0], rtol=1e-12)
    st, _ = runs.stability_of([carmod.with_static_heights(base, 14.0, 35.0)],
                              np.arange(0.0, 290.0 + 1e-9, sweep.STABILITY_STEP_KPH))
    assert res.stab_onset_kph[0] == pytest.approx(st.onset_kph[0], abs=1e-9)
    v_alone = runs.simulate([s3]).verdicts[0]
    v = res.td[i]
    assert v.porpoising == v_alone.porpoising and v.peak_g == pytest.approx(v_alone.peak_g, rel=1e-12)
    assert res.base_index == 0


def test_recommendation_rule_on_a_hand_made_grid():
    downforce = np.array([100.0, 120.0, 130.0, 110.0])
    porpoises = np.array([False, False, True, False])
    shift = np.array([0.0, 1.5, 0.2, 0.9])
    eligible, best = sweep.recommend(downforce, porpoises, shift, 1.0)
    assert list(eligible) == [True, False, False, True]
    assert best == 3     # 130 porpoises, 120 moves the balance too far
    eligible, best = sweep.recommend(downforce, np.ones(4, bool), shift, 1.0)
    assert best == -1 and not eligible.any()


def test_sweep_recommends_setup3_on_the_papers_grid(small):
    _, res = small
    assert res.best == 3
    assert res.porpoises()[0]           # the base porpoises


def test_margin_and_height_tolerance_rule_out_a_pick_that_is_on_the_edge():
    """#3 (19/45 mm) clears 290 kph, but 1 mm lower at both ends it porpoises before 300 kph: with
    the default 10 kph margin and 1 mm tolerance it is not recommended, and the reason names it."""
    base = load_setup(S2)
    grid = sweep.Grid(np.array([0.0, 5.0]), np.array([0.0, 10.0]))
    res = sweep.run(base, grid, Rule(ref_speeds_kph=(150, 250), top_speed_kph=290, balance_tolerance_pct=1,
                                    time_domain=False))
    low = carmod.with_static_heights(base, 18.0, 44.0)
    st, _ = runs.stability_of([low], sweep.stability_speeds(290.0, 10.0))
    assert 290.0 <= st.onset_kph[0] < 300.0          # the neighbour's own onset, by itself
    tried = {i: why for i, ok, why in res.checked}
    assert 3 in tried and f"porpoises from {st.onset_kph[0]:.0f} kph at -1/-1 mm (linear)" == tried[3]
    assert res.best != 3
    assert np.isfinite(res.onset_margin_kph[0]) and res.onset_margin_kph[0] == pytest.approx(
        res.stab_onset_kph[0] - 290.0)
    # every point the rule calls eligible clears the top speed by the margin
    assert (np.nan_to_num(res.onset_kph[res.eligible], nan=np.inf) >= 300.0).all()


def test_sweep_cli_marks_base_and_best_and_exports(tmp_path):
    out = tmp_path / "sweep.csv"
    args = ["sweep", str(S2), "--front", "0:10:5", "--rear", "0:20:10", "--no-time-domain", "--margin-kph", "0",
            "--rh-tolerance-mm", "0"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0
    assert "base" in r.stdout and "BEST" in r.stdout and "recommended: point" in r.stdout
    r = runner.invoke(app, args + ["-o", str(out)])
    assert r.exit_code == 0 and out.read_text().count("\n") == 10
    r = runner.invoke(app, args + ["-f", "json"])
    doc = json.loads(r.stdout)
    assert doc["summary"]["recommended_frh_mm"] == 19.0 and doc["summary"]["recommended_rrh_mm"] == 45.0


@pytest.mark.parametrize("opts, text", [(["--front", "0:10"], "START:STOP:STEP"),
                                         (["--front", "10:0:2"], "STOP >= START"),
                                         (["--rear", "a:b:c"], "expected START:STOP:STEP"),
                                         (["--front", "-20:0:5"], "<= 0 mm"),
                                         (["--front", "0:100:1"], "more than the 60"),
                                         (["--balance-tolerance", "-1"], "tolerance")])
def test_bad_grid_options(opts, text):
    r = runner.invoke(app, ["sweep", str(S2), "--no-time-domain"] + opts)
    assert r.exit_code == 2
    assert text in r.stderr and "Traceback" not in r.stderr


def test_a_quarter_cars_sweep_refuses_what_it_has_not():
    """A quarter car sweeps its one static height (below); a rear axis, a study or a scenario it has not."""
    for extra in (["--rear", "0:4:2"], ["--vary", "suspension.spring_n_per_mm=100:200:50"], ["--objective", "laptime"]):
        r = runner.invoke(app, ["sweep", str(CONFIGS / "quarter_dynamic.yaml"), *extra])
        assert r.exit_code == 2 and "quarter car" in r.stderr, (extra, r.output)


def test_absolute_grid():
    r = runner.invoke(app, ["sweep", str(S2), "--front", "14:19:5", "--rear", "35:45:10", "--absolute",
                            "--no-time-domain", "-f", "json", "--margin-kph", "0", "--rh-tolerance-mm", "0"])
    assert r.exit_code == 0
    rows = json.loads(r.stdout)["rows"]
    assert [(row["frh_static_mm"], row["rrh_static_mm"]) for row in rows] == [(14, 35), (14, 45), (19, 35), (19, 45)]
    assert rows[0]["base"] and rows[3]["recommended"]


@pytest.fixture(scope="module")
def default_sweep():
    """The main command on the bundled #2 (81 points, the time domain, the candidates' checks)."""
    r = runner.invoke(app, ["sweep", str(S2)])
    assert r.exit_code == 0, r.output
    j = runner.invoke(app, ["sweep", str(S2), "-f", "json"])
    return r.stdout, json.loads(j.stdout)


def test_the_answer_comes_first_and_the_table_fits_120_columns(default_sweep):
    text, _ = default_sweep
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:2] == ["point", "frh_static_mm"])
    rec = next(i for i, line in enumerate(lines) if line.startswith("recommended: point"))
    grid = next(i for i, line in enumerate(lines) if line.startswith("onset speed [kph]"))
    assert rec < grid < header
    assert "downforce" in lines[rec + 1] and "base's" in lines[rec + 1]
    assert any("lowest ride heights" in line for line in lines[rec:grid])
    assert max(len(line) for line in lines if "─" not in line) <= 120
    assert "eligible needs" not in text


def test_every_point_says_why_it_is_not_the_pick(default_sweep):
    _, doc = default_sweep
    rows = doc["rows"]
    codes = {r["ruled_out"] for r in rows}
    assert codes <= set(sweep.RULED_OUT) | {""}
    best = doc["summary"]["recommended_point"]
    assert rows[best]["ruled_out"] == "" and rows[best]["ruled_out_detail"] == "recommended"
    better = [r for r in rows if r["eligible"] and r["downforce_250kph_n"] > rows[best]["downforce_250kph_n"]]
    assert better and all(r["ruled_out"] in ("tolerance", "seeds") for r in better)  # seen: points 49 and 50
    for r in rows:
        if r["ruled_out"] == "onset":
            assert r["onset_kph"] < 290
        if r["ruled_out"] == "balance":
            assert r["balance_shift_max_pct"] > 1.0
    grid = doc["summary"]["grid"]
    assert len(grid["onset_kph"]) == len(grid["frh_static_mm"]) and grid["ruled_out"][0][0] == rows[0]["ruled_out"]
    on = [r["onset_kph"] for r in rows[:len(grid["rrh_static_mm"])]]
    assert grid["onset_kph"][0] == pytest.approx(on)


def test_no_pick_gives_the_nearest_miss_and_what_would_move_it():
    r = runner.invoke(app, ["sweep", str(S2), "--front", "0:10:5", "--rear", "0:20:10", "--no-time-domain"])
    assert r.exit_code == 0
    assert "recommended: none" in r.stdout and "nearest miss: point" in r.stdout
    assert "what would move it: raising the static" in r.stdout


def test_a_pick_on_the_grids_edge_says_so():
    r = runner.invoke(app, ["sweep", str(S2), "--front", "0:10:5", "--rear", "0:20:10", "--no-time-domain",
                            "--margin-kph", "0", "--rh-tolerance-mm", "0"])
    assert r.exit_code == 0
    doc = runner.invoke(app, ["sweep", str(S2), "--front", "0:10:5", "--rear", "0:20:10", "--no-time-domain",
                              "--margin-kph", "0", "--rh-tolerance-mm", "0", "-f", "json"]).stdout
    best = json.loads(doc)["summary"]["recommended_point"]
    on_edge = best // 3 in (0, 2) or best % 3 in (0, 2)
    assert ("on the grid's edge" in r.stdout) == on_edge
    f1 = runner.invoke(app, ["sweep", str(CONFIGS / "setup_f1_scan.yaml"), "--no-time-domain"])
    assert "on the grid's edge at the FRH highest (24 mm) and the RRH highest (120 mm)" in f1.stdout


def test_the_floor_clearance_is_part_of_the_rule():
    args = ["sweep", str(S2), "--front", "0:10:5", "--rear", "0:20:10", "--no-time-domain", "--margin-kph", "0",
            "--rh-tolerance-mm", "0", "-f", "json"]
    free = json.loads(runner.invoke(app, args).stdout)
    tight = json.loads(runner.invoke(app, args + ["--min-clearance-mm", "11"]).stdout)
    for row in tight["rows"]:
        low = min(row["min_frh_mm"], row["min_rrh_mm"])
        if row["eligible"]:
            assert low > 11
        elif low <= 11 and row["ruled_out"] not in ("onset", "margin"):
            assert row["ruled_out"] == "clearance" and "floor comes down" in row["ruled_out_detail"]
    assert any(r["ruled_out"] == "clearance" for r in tight["rows"])
    assert sum(r["eligible"] for r in tight["rows"]) < sum(r["eligible"] for r in free["rows"])


def test_a_quarter_car_sweeps_its_one_static_height_by_the_same_rule():
    """The pick: the most downforce at the decision speed among heights whose onset clears the top
    speed plus the margin, still so 1 mm either way (checked here with the stability analysis)."""
    import ridecalc
    from ridecalc.analysis import runs

    s = ridecalc.load_setup(CONFIGS / "quarter_dynamic.yaml")
    r = ridecalc.sweep(s, front_mm=(50, 66, 2), margin_kph=0.0, time_domain=False)
    res = r.data
    assert res.heights_mm[0] == 40.0 and res.base_index == 0        # the base's own height is a point
    speeds = np.arange(0.0, 250 + 20 + 1e-9, 5.0)

    def onset(h):
        st, _ = runs.stability_of([s.model_copy(update={"static_ride_height_mm": h})],
                                  np.unique(np.concatenate([speeds, [250.0]])), bottoming_ends=True)
        return float(np.fmin(st.onset_kph[0], st.divergence_kph[0]))

    k = res.ref_kph.index(res.decision_kph)
    holds = [h for h in res.heights_mm if all(np.nan_to_num(onset(h + d), nan=np.inf) >= 250 for d in (-1, 0, 1))]
    best = max(holds, key=lambda h: res.downforce_n[list(res.heights_mm).index(h), k])
    assert res.heights_mm[res.best] == best
    assert r.summary["recommended_rh_mm"] == best and r.report.rows[res.best][-1] == ""
