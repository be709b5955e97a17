"""compare: deltas of two setups and --fail-if for CI scripts."""

from __future__ import annotations

import json
import os

import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.analysis import comparison as compare
from ridecalc.cli import app
from ridecalc.errors import InputError

runner = CliRunner()
S2, S3, S4 = (str(CONFIGS / f) for f in ("setup2_porpoising.yaml", "setup3_raised_5_10.yaml",
                                         "setup4_raised_10_20.yaml"))


def test_compare_json_deltas_are_b_minus_a():
    r = runner.invoke(app, ["compare", S2, S4, "--no-time-domain", "-f", "json"])
    assert r.exit_code == 0
    rows = {row["figure"]: row for row in json.loads(r.stdout)["rows"]}
    d = rows["downforce_250kph_n"]
    assert d["delta"] == pytest.approx(d["b"] - d["a"])
    assert d["delta"] < 0                       # #4 buys stability with downforce
    assert rows["rrh_250kph_mm"]["b"] > rows["rrh_250kph_mm"]["a"]
    assert rows["stability_onset_kph"]["b"] is None   # no onset: infinite, null in JSON


def test_fail_if_exits_1_only_when_a_condition_holds():
    r = runner.invoke(app, ["compare", S2, S3, "--no-time-domain", "--fail-if", "delta.downforce_250kph_n < 0"])
    assert r.exit_code == 0
    r = runner.invoke(app, ["compare", S2, S4, "--no-time-domain", "--fail-if", "delta.downforce_250kph_n < 0"])
    assert r.exit_code == 1 and "--fail-if holds" in r.stderr
    r = runner.invoke(app, ["compare", S4, S2, "--no-time-domain", "--fail-if", "b.stability_onset_kph < 290"])
    assert r.exit_code == 1


@pytest.mark.parametrize("cond", ["downforce > 3", "delta.downforce_250kph_n ~ 3", "c.frh_150kph_mm < 1"])
def test_bad_conditions_are_bad_usage(cond):
    r = runner.invoke(app, ["compare", S2, S3, "--no-time-domain", "--fail-if", cond])
    assert r.exit_code == 2 and "expected WHICH.NAME OP NUMBER" in r.stderr


def test_unknown_figure_names_the_known_ones():
    cmp = compare.Comparison("a", "b", [("x_n", 1.0, 2.0)])
    with pytest.raises(InputError, match="there are: x_n"):
        compare.failing(cmp, ["a.y_n > 0"])
    assert compare.failing(cmp, ["delta.x_n >= 1"]) == ["delta.x_n >= 1 (it is 1)"]


def test_two_missing_onsets_differ_by_zero():
    """#1 and #4 have no onset to 290 kph: their delta is 0, so '< 0' does not hold, '>= 0' does."""
    a, b = str(CONFIGS / "setup1_baseline.yaml"), str(CONFIGS / "setup4_raised_10_20.yaml")
    base = ["compare", a, b, "--no-time-domain", "--speeds", "250"]
    assert CliRunner().invoke(app, base + ["--fail-if", "delta.stability_onset_kph < 0"]).exit_code == 0
    r = CliRunner().invoke(app, base + ["--fail-if", "delta.stability_onset_kph >= 0", "-f", "json"])
    assert r.exit_code == 1
    rows = {row["figure"]: row for row in json.loads(r.stdout)["rows"]}
    assert rows["stability_onset_kph"]["delta"] == 0


def test_any_number_of_setups_against_the_first_with_what_differs_first():
    r = runner.invoke(app, ["compare", S2, S3, S4, "--no-time-domain", "--speeds", "250", "-f", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    rows = {row["figure"]: row for row in doc["rows"]}
    d = rows["downforce_250kph_n"]
    assert d["delta_b"] == pytest.approx(d["b"] - d["a"]) and d["delta_c"] == pytest.approx(d["c"] - d["a"])
    # #3 and #4 are #2 with other static heights, through their car: chains: that is all that differs
    assert doc["summary"]["differs"] == {"static_ride_height_mm.front": [14, 19, 24],
                                         "static_ride_height_mm.rear": [35, 45, 55]}
    table = runner.invoke(app, ["compare", S2, S3, S4, "--no-time-domain", "--speeds", "250"]).stdout
    assert table.index("what differs") < table.index("figure")
    held = runner.invoke(app, ["compare", S2, S3, S4, "--no-time-domain", "--speeds", "250",
                               "--fail-if", "delta_c.downforce_250kph_n < 0"])
    assert held.exit_code == 1
    bad = runner.invoke(app, ["compare", S2, S3, "--no-time-domain", "--fail-if", "delta_c.downforce_250kph_n < 0"])
    assert bad.exit_code == 2 and "this comparison has 2 setups" in bad.stderr


def test_what_differs_names_the_keys_a_setup_adds():
    cmp = compare.differences([load(CONFIGS / "setup1_baseline.yaml"), load(CONFIGS / "setup2_porpoising.yaml")])
    keys = dict(cmp)
    assert keys["aero.decay.exponent"] == [None, 7.0] and keys["aero.unsteady.time_constant_s"] == [None, 0.03]
    assert "static_ride_height_mm.front" not in keys  # the same 14 mm in both


def test_one_file_reached_two_ways_is_not_a_difference(tmp_path, monkeypatch):
    """A setup of changes elsewhere (optimise -o, target -o) reaches the car's maps by another path."""
    other = tmp_path / "deep" / "er"
    other.mkdir(parents=True)
    (other / "b.yaml").write_text(f"car: {os.path.relpath(CONFIGS / 'setup2_porpoising.yaml', other)}\n"
                                  "name: b\nstatic_ride_height_mm: {front: 16, rear: 38}\n")
    monkeypatch.chdir(other)
    cmp = dict(compare.differences([load(CONFIGS / "setup2_porpoising.yaml"), load("b.yaml")]))
    assert set(cmp) == {"static_ride_height_mm.front", "static_ride_height_mm.rear"}


def load(path):
    from ridecalc.input.config import load_setup

    return load_setup(path)
