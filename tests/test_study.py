"""Design studies (sweep --vary): keys validated before any work, points equal to single runs, the
designs, and the sensitivity summary."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.analysis import runs, study
from ridecalc.analysis.setups import with_values
from ridecalc.cli import app
from ridecalc.errors import InputError
from ridecalc.input.config import load_setup

S2 = str(CONFIGS / "setup2_porpoising.yaml")
runner = CliRunner()


@pytest.mark.parametrize("vary, msg", [("suspension.rear.spring=1:2:1", "no such key"),
                                       ("name=1,2", "not a number"),
                                       ("aero.czs.reference_m2=3,4", "maps cannot vary"),
                                       ("suspension.rear.spring_n_per_mm=1:0:1", "STOP >= START"),
                                       ("suspension.rear.spring_n_per_mm", "expected KEY="),
                                       ("suspension.rear.spring_n_per_mm=-5,500", "--vary at suspension.rear")])
def test_bad_vary_exits_2_before_any_work(vary, msg):
    r = runner.invoke(app, ["sweep", S2, "--vary", vary, "--no-time-domain"])
    assert r.exit_code == 2 and msg in r.stderr and "Traceback" not in r.stderr


def test_study_points_equal_single_runs_and_the_sensitivity_has_the_physics_sign():
    r = runner.invoke(app, ["sweep", S2, "--vary", "suspension.rear.spring_n_per_mm=400:600:100",
                            "--vary", "static_ride_height_mm.rear=35,39", "--no-time-domain", "-f", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    rows = doc["rows"]
    assert len(rows) == 6 and {row["suspension.rear.spring_n_per_mm"] for row in rows} == {400, 500, 600}
    base = load_setup(S2)
    one = rows[3]   # 500 N/mm, 39 mm
    s = with_values(base, {"suspension.rear.spring_n_per_mm": 500, "static_ride_height_mm.rear": 39}, "x")
    _, res = runs.solve([s], [250.0])
    assert one["downforce_250kph_n"] == pytest.approx(float(res["aero_f"][0, 0] + res["aero_r"][0, 0]), rel=1e-9)
    st, _ = runs.stability_of([s], np.arange(0.0, 320.0 + 1e-9, 5.0))
    assert one["stability_onset_kph"] == pytest.approx(float(st.onset_kph[0]), abs=1e-6)
    assert rows[2]["base"] and not rows[3]["base"]          # 500 N/mm at the base's 35 mm
    sens = doc["summary"]["sensitivity"]
    # a stiffer rear spring and a higher rear both delay the onset: highest at their top values
    spring, rear = sens["onset_kph:suspension.rear.spring_n_per_mm"], sens["onset_kph:static_ride_height_mm.rear"]
    assert spring["end_to_end"] > 0 and spring["highest_at"] == 600 and spring["spread"] > 0
    assert rear["end_to_end"] > 0 and rear["highest_at"] == 39


def test_sampled_designs_stay_in_their_ranges():
    f = [study.parse_vary("a.b=1:3"), study.parse_vary("c=5,7,9"), study.parse_vary("d=300:700:100")]
    pts = study.design(f, samples=200, kind="lhs", seed=3)
    assert pts.shape == (200, 3) and pts[:, 0].min() >= 1 and pts[:, 0].max() <= 3
    assert set(np.unique(pts[:, 1])) == {5.0, 7.0, 9.0}
    # a stepped key is sampled among its values: a 304.7 N/mm spring cannot be bought
    assert set(np.unique(pts[:, 2])) == {300.0, 400.0, 500.0, 600.0, 700.0}
    # ... each as often as the others in a Latin hypercube (200 strata over 5 values: 40 each)
    assert np.unique(pts[:, 2], return_counts=True)[1].tolist() == [40] * 5
    # a continuous range (LO:HI): one point in each of the 200 strata
    assert len(np.unique(np.floor((pts[:, 0] - 1) / 2 * 200))) == 200
    again = study.design(f, samples=200, kind="lhs", seed=3)
    np.testing.assert_array_equal(pts, again)
    rand = study.design(f, samples=200, kind="random", seed=3)
    assert set(np.unique(rand[:, 2])) <= {300.0, 400.0, 500.0, 600.0, 700.0}
    grid = study.design(f[1:])
    assert grid.shape == (3 * 5, 2)
    with pytest.raises(InputError, match="LO:HI has no grid"):
        study.design(f)


def test_vary_as_a_mapping():
    """The API's vary: a list is a catalogue, a tuple a range (with or without a step)."""
    f = study.factors_from({"a": [250, 275, 300], "b": (1.0, 2.0, 0.5), "c": (0, 1), "d": "1:2:1"})
    assert [x.listed for x in f] == [True, False, False, False]
    assert f[1].values == (1.0, 1.5, 2.0) and f[2].continuous and f[3].values == (1.0, 2.0)
    assert f == study.factors_from(["a=250,275,300", "b=1:2:0.5", "c=0:1", "d=1:2:1"])
    for bad in ({"a": (1,)}, {"a": []}, {"a": (2, 1)}, {"a": "x"}, {"a": [float("nan")]}, {"a": None}):
        with pytest.raises(InputError, match="vary|--vary"):
            study.factors_from(bad)
    with pytest.raises(InputError, match="expected strings"):
        study.factors_from([("a", 1)])
