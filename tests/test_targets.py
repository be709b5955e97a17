"""``ridecalc target``: the inverse of solve, against closed forms and the forward solve."""

from __future__ import annotations

import json

import pytest
import yaml
from conftest import CONFIGS

import ridecalc
from ridecalc import api, cli
from ridecalc.input.config import load_setup

S2 = CONFIGS / "setup2_porpoising.yaml"


def test_linear_springs_and_constant_aero_give_the_statics_by_hand(simple_car):
    """Constant aero and linear springs: each axle's drop at a speed does not depend on the static
    heights, so the static height for a target is the target plus the drop."""
    s = load_setup(simple_car())
    base = api.solve(s, [0.0, 100.0, 200.0])
    drop_f = s.static_ride_height_mm.front - base.frh_mm[-1]
    drop_r = s.static_ride_height_mm.rear - base.rrh_mm[-1]
    r = api.target(s, at_kph=200, frh_mm=12.0, rrh_mm=30.0)
    ch = r.summary["changes"]
    assert s.static_ride_height_mm.front + ch["static_ride_height_mm.front"] == pytest.approx(12.0 + drop_f, abs=1e-6)
    assert s.static_ride_height_mm.rear + ch["static_ride_height_mm.rear"] == pytest.approx(30.0 + drop_r, abs=1e-6)


def test_a_wing_angle_restores_the_balance_by_eq3(simple_car):
    """Constant 40 % balance plus a wing adding 0.35 points a degree (Eq. 3's b2): 43.5 % needs 10 deg."""
    car = simple_car()
    (car.parent / "wing.yaml").write_text(f"car: {car.name}\n"
                                          "aero: {wings: [{quantity: balance, angle_deg: 0.0, b: [0.0, 0.35, 0.0]}]}\n")
    s = load_setup(car.parent / "wing.yaml")
    r = api.target(s, at_kph=200, frh_mm=12.0, rrh_mm=30.0, balance_pct=43.5, by=["aero.wings.0.angle_deg"])
    assert r.summary["changes"]["aero.wings.0.angle_deg"] == pytest.approx(10.0, abs=1e-6)
    assert r.summary["achieved"]["balance"] == pytest.approx(43.5, abs=1e-3)


def test_the_new_setup_solves_to_the_targets_and_names_the_original(tmp_path, capsys):
    """#2 to 8/30 mm at 250 kph: the static heights a crew sets (0.1 mm steps) and the verdict of
    that setup first; it porpoises from 288 kph, under the 290 top speed, so -o writes it only
    with --write-failing, and exits 1 either way."""
    out = tmp_path / "new.yaml"
    code = cli.main(["target", str(S2), "--at", "250", "--frh", "8", "--rrh", "30", "-o", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 1 and not out.exists() and "not written" in err and "--write-failing" in err
    assert stdout.splitlines()[1].startswith("the new setup: fails the rule") and "porpoises from 288 kph" in stdout
    code = cli.main(["target", str(S2), "--at", "250", "--frh", "8", "--rrh", "30", "-o", str(out),
                     "--write-failing"])
    stdout, err = capsys.readouterr()
    assert code == 1 and out.exists(), err
    assert "static FRH +" in stdout and "static RRH +" in stdout and "at 290 kph" in stdout
    text = out.read_text()
    assert "# verdict: fails the rule" in text and "porpoises from 288 kph" in text
    doc = yaml.safe_load(text)
    assert set(doc) == {"car", "name", "static_ride_height_mm"}  # only what changed
    assert (tmp_path / doc["car"]).resolve() == S2.resolve()
    assert doc["static_ride_height_mm"] == {"front": 17.1, "rear": 43.8}  # 17.0875 and 43.8089 as solved
    r = api.solve(load_setup(out), [0.0, 100.0, 200.0, 250.0])
    assert r.frh_mm[-1] == pytest.approx(8.0, abs=0.05) and r.rrh_mm[-1] == pytest.approx(30.0, abs=0.05)


def test_a_target_that_holds_is_written_with_its_verdict(tmp_path, capsys):
    """#2 to higher dynamic heights (12/34 mm at 250 kph) with its balance kept by the rear flap
    clears the rule: exit 0, written, and its verdict (the same function the sweep asks) holds
    for the file as loaded. Without the flap the balance moves 1.03 %-points against the setup's:
    it fails (the tolerance is 1)."""
    out = tmp_path / "up.yaml"
    code = cli.main(["target", str(S2), "--at", "250", "--frh", "12", "--rrh", "34", "-f", "json", "-o", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 1 and "balance moves 1.03 %-points" in stdout and not out.exists()
    code = cli.main(["target", str(S2), "--at", "250", "--frh", "12", "--rrh", "34", "--balance", "41.9", "--by",
                     "aero.wings.0.angle_deg", "-o", str(out), "-f", "json"])
    stdout, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(stdout)["summary"]
    assert doc["verdict"]["holds"] is True and "# verdict: holds the rule" in out.read_text()
    assert ridecalc.judge(load_setup(out)).holds


def test_adjusters_give_the_crew_units(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(f"car: {S2}\nadjusters: {{front: {{name: pushrod turns, mm_per_unit: 1.25}}}}\n")
    r = api.target(load_setup(path), at_kph=250, frh_mm=8.0)
    change = r.summary["changes"]["static_ride_height_mm.front"]
    assert f"front {change / 1.25:+.2f} pushrod turns" in " ".join(r.notes)


@pytest.mark.parametrize("args, says", [
    (["--at", "250", "--balance", "43"], "needs --by"),
    (["--at", "250", "--frh", "-5"], "outside the aero map"),
    (["--at", "250"], "give what to reach"),
    (["--at", "250", "--frh", "8", "--by", "mass.nothing"], "no such key"),
    (["--at", "250", "--frh", "8", "--by", "aero.fit"], "not a number"),
    (["--at", "250", "--frh", "8", "-o", "new.png"], "not .png"),
    (["--at", "250", "--frh", "8", "-o", "a.json", "-o", "b.csv"], "one results file at a time"),
])
def test_unreachable_or_malformed_targets_say_why(args, says, capsys):
    code = cli.main(["target", str(S2), *args])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and says in err and "Traceback" not in err, err


def test_a_balance_beyond_the_wings_range_says_which_key(tmp_path, capsys):
    path = tmp_path / "w.yaml"
    path.write_text(f"car: {S2}\naero: {{wings: [{{quantity: balance, angle_deg: 0.0, b: [0.0, 0.35, 0.0]}}]}}\n")
    code = cli.main(["target", str(path), "--at", "250", "--balance", "80", "--by", "aero.wings.0.angle_deg"])
    out, err = capsys.readouterr()
    assert code == 2 and "aero.wings.0.angle_deg" in err and "not reachable" in err
