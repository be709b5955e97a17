"""Scenarios: named key overrides (fuel, wear) that the sweep's pick must hold in; --scenario."""

from __future__ import annotations

import json

import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc import cli
from ridecalc.analysis import scenarios
from ridecalc.cli import app
from ridecalc.errors import InputError
from ridecalc.input.config import load_setup

S2 = CONFIGS / "setup2_porpoising.yaml"
runner = CliRunner()


def _setup(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(f"car: {S2}\n" + text)
    return path


def test_values_replace_static_heights_and_deltas_add(tmp_path):
    s = load_setup(_setup(tmp_path, "scenarios:\n  hot: {conditions.air_density_kg_m3: 1.1, "
                                    "mass: {cg_height_m: {delta: 0.01}}}\n"))
    assert list(s.scenarios) == ["full_fuel", "empty_fuel", "worn_plank", "hot"]  # the car's, then its own
    full = scenarios.apply(s, "full_fuel")
    assert full.mass.total_kg == 745 and full.static_ride_height_mm.front == pytest.approx(13.3)
    assert full.static_ride_height_mm.rear == pytest.approx(34.1)
    # the floor's aero does not wear with the plank: the decay keeps the setup's static reference
    worn = scenarios.apply(s, "worn_plank")
    assert worn.static_ride_height_mm.front == 13.0 and worn.aero.decay.reference.front_mm == 14.0
    hot = scenarios.apply(s, "hot")
    assert hot.conditions.air_density_kg_m3 == 1.1 and hot.mass.cg_height_m == pytest.approx(0.30)


@pytest.mark.parametrize("spec, says", [("{mass.nothing_kg: 1}", "no such key"),
                                        ("{mass.total_kg: heavy}", "expected a finite number"),
                                        ("{mass.total_kg: {delta: .nan}}", "expected a finite number"),
                                        ("{mass.total_kg: {delta: 1, extra: 2}}", "{delta: X} alone"),
                                        ("{name: 3}", "not a number")])
def test_a_bad_scenario_is_named_with_its_line_when_the_setup_loads(tmp_path, spec, says):
    with pytest.raises(InputError) as e:
        load_setup(_setup(tmp_path, f"scenarios:\n  bad: {spec}\n"))
    text = " ".join(e.value.problems)
    assert "s.yaml:3: scenarios.bad." in text and says in text, text


def test_an_impossible_scenario_is_named_when_applied(tmp_path):
    s = load_setup(_setup(tmp_path, "scenarios:\n  light: {mass.total_kg: 50}\n"))
    with pytest.raises(InputError, match="scenario light"):
        scenarios.apply(s, "light")


def test_scenario_runs_any_command_as_the_same_setup_written_out(tmp_path, capsys):
    code = cli.main(["solve", str(S2), "--speeds", "250", "-f", "csv", "--scenario", "full_fuel"])
    served, _ = capsys.readouterr()
    written = tmp_path / "full.yaml"
    written.write_text(f"car: {S2}\nmass: {{total_kg: 745}}\nstatic_ride_height_mm: {{front: 13.3, rear: 34.1}}\n"
                       "aero: {decay: {reference: {front_mm: 14.0, rear_mm: 35.0}}}\n")
    assert code == 0 and cli.main(["solve", str(written), "--speeds", "250", "-f", "csv"]) == 0
    alone, _ = capsys.readouterr()
    assert served == alone
    assert cli.main(["solve", str(S2), "--scenario", "nope"]) == 2
    assert "no scenario 'nope'" in capsys.readouterr()[1]


def test_the_pick_must_hold_in_every_scenario(tmp_path):
    args = ["--front", "0:10:5", "--rear", "0:20:10", "--no-time-domain", "--margin-kph", "0",
            "--rh-tolerance-mm", "0", "-f", "json"]
    plain = json.loads(runner.invoke(app, ["sweep", str(S2), *args]).stdout)
    pick = plain["summary"]["recommended_point"]
    assert plain["rows"][pick]["frh_static_mm"] == 19.0  # #3, as the paper raised it
    assert set(plain["summary"]["scenario_onsets_kph"][str(pick)]) == {"full_fuel", "empty_fuel", "worn_plank"}
    low = _setup(tmp_path, "scenarios:\n  sagging: {static_ride_height_mm: {front: -6, rear: -6}}\n")
    doc = json.loads(runner.invoke(app, ["sweep", str(low), *args]).stdout)
    row = doc["rows"][pick]
    assert row["ruled_out"] == "scenario:sagging" and "in scenario sagging" in row["ruled_out_detail"]
    assert doc["summary"]["recommended_point"] != pick


def test_the_api_gives_a_setup_in_a_scenario():
    import ridecalc

    s = ridecalc.load_setup(S2)
    full = ridecalc.scenario(s, "full_fuel")
    assert full.mass.total_kg == 745 and "scenario" in ridecalc.__all__
    assert ridecalc.solve(full, [250]).frh_mm[0] < ridecalc.solve(s, [250]).frh_mm[0]  # heavier: lower


def test_a_scenario_applies_to_each_grid_point_and_to_the_targets_unknowns(tmp_path, capsys):
    """--scenario on sweep: each point in the scenario, reported at its own (pad) static heights;
    on target: the static heights that give the targets once the scenario's changes are on top."""
    from ridecalc import api

    base = load_setup(S2)
    full = api.sweep(base, front_mm=(0, 4, 4), rear_mm=(0, 8, 8), time_domain=False, scenario="full_fuel")
    assert sorted(set(full.data.frh_mm)) == [14.0, 18.0] and full.data.base_index == 0
    point = api.solve(scenarios.apply(base, "full_fuel"), [150.0, 250.0])
    assert full.data.downforce_n[0, 1] == pytest.approx(point.downforce_n[1], rel=1e-9)
    out = tmp_path / "t.yaml"
    # the new setup porpoises from 264 kph: written on request, exit 1
    assert cli.main(["--scenario", "full_fuel", "target", str(S2), "--at", "250", "--frh", "8", "-o", str(out),
                     "--write-failing"]) == 1
    assert "porpoises from 264 kph" in capsys.readouterr().out
    written = load_setup(out)
    assert api.solve(scenarios.apply(written, "full_fuel"), [0.0, 100.0, 200.0, 250.0]).frh_mm[-1] == \
        pytest.approx(8.0, abs=0.05)  # the static heights on the crew's 0.1 mm
