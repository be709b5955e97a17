"""A wing the engineer turns (#35): one entry, one angle for everything it moves (Eq. 3 per quantity),
a per-setup number in a batch like the maps' correlation: studied, optimised, targeted and set."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

import ridecalc
from ridecalc.analysis import runs
from ridecalc.cli import app
from ridecalc.errors import InputError
from ridecalc.input.rule import Rule

S2 = CONFIGS / "setup2_porpoising.yaml"
ANGLE = "aero.wings.0.angle_deg"
runner = CliRunner()


@pytest.fixture(scope="module")
def s2():
    return ridecalc.load_setup(S2)


def test_the_bundled_flap_at_its_reference_angle_adds_nothing(s2, tmp_path):
    """Eq. 3 with a = the angle change: at 12 deg (the maps') CzS, CdS and balance are the maps'."""
    w = s2.aero.wings[0]
    assert (w.name, w.angle_deg, w.reference_angle_deg) == ("rear_flap", 12.0, 12.0)
    bare = tmp_path / "bare.yaml"
    bare.write_text(f"car: {S2}\naero: {{wings: []}}\n")
    a = ridecalc.solve(s2, [150, 250]).downforce_n
    b = ridecalc.solve(bare, [150, 250]).downforce_n
    assert np.array_equal(a, b)


def test_one_angle_moves_every_quantity_by_eq3(s2):
    """Two degrees more flap: CzS + (b1 a^2 + b2 a), CdS likewise, the balance by its own terms
    (%-points), against the quasi-static solve at the same ride heights read back from the maps."""
    from ridecalc.analysis import aeromaps

    more = ridecalc.set_values(s2, {ANGLE: 14})
    m0, m1 = aeromaps.load(s2), aeromaps.load(more)
    x, y = 10.0, 30.0
    a = 2.0
    assert m1.czs(x, y) - m0.czs(x, y) == pytest.approx(-0.0006 * a * a + 0.036 * a, abs=1e-12)
    assert m1.cds(x, y) - m0.cds(x, y) == pytest.approx(0.0001 * a * a + 0.012 * a, abs=1e-12)
    assert 100 * (m1.balance(x, y) - m0.balance(x, y)) == pytest.approx(0.007 * a * a - 0.43 * a, abs=1e-9)


def test_a_batch_of_wing_angles_equals_each_setup_alone(s2):
    """The maps are the first setup's; each setup's own angle is its offset in the batch (as the
    correlation scales are): quasi-static, stability and time domain agree with one-by-one runs."""
    angles = (8.0, 12.0, 15.0)
    group = [ridecalc.set_values(s2, {ANGLE: a}) for a in angles]
    _, both = runs.solve(group, [150.0, 250.0])
    st, _ = runs.stability_of(group, np.arange(0.0, 321.0, 5.0))
    short = [g.model_copy(update={"manoeuvre": g.manoeuvre.model_copy(update={"duration_s": 3.0,
                                                                               "from_kph": 240.0})}) for g in group]
    td = runs.simulate(short, seeds=1).sim
    for i, g in enumerate(group):
        _, one = runs.solve([g], [150.0, 250.0])
        np.testing.assert_allclose(both["frh"][i], one["frh"][0], rtol=1e-12)
        np.testing.assert_allclose(both.balance_front[i], one.balance_front[0], rtol=1e-12)
        alone, _ = runs.stability_of([g], np.arange(0.0, 321.0, 5.0))
        assert st.onset_kph[i] == pytest.approx(alone.onset_kph[0], rel=1e-9)
        sim = runs.simulate([short[i]], seeds=1).sim
        np.testing.assert_allclose(td["frh"][i], sim["frh"][0], rtol=1e-9, atol=1e-12)
    assert st.onset_kph[0] > st.onset_kph[1] > st.onset_kph[2]  # more flap, more rear load: earlier


def test_the_old_one_quantity_entries_still_load_as_they_were(tmp_path):
    old = tmp_path / "old.yaml"
    old.write_text(f"car: {S2}\naero: {{wings: [{{quantity: balance, angle_deg: 2.0, b: [0.0, 0.5, 0.0]}}]}}\n")
    new = tmp_path / "new.yaml"
    new.write_text(f"car: {S2}\naero: {{wings: [{{name: flap, angle_deg: 2.0, reference_angle_deg: 0, balance: {{b: [0.0, 0.5, 0.0]}}}}]}}\n")
    a, b = ridecalc.solve(old, [250]), ridecalc.solve(new, [250])
    assert any("one wing is one entry with one angle" in w for w in ridecalc.check(old).extra["warnings"])
    assert a.balance_front_pct[0] == pytest.approx(b.balance_front_pct[0], abs=1e-12)
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"car: {S2}\naero: {{wings: [{{name: flap, angle_deg: 2.0, reference_angle_deg: 0}}]}}\n")
    with pytest.raises(InputError) as exc:
        ridecalc.load_setup(bad)
    assert "moves at least one of czs, cds, balance" in exc.value.problems[0] and ":2:" in exc.value.problems[0]


def test_target_turns_the_flap_for_a_balance(tmp_path):
    out = tmp_path / "t.yaml"
    r = runner.invoke(app, ["target", str(S2), "--at", "250", "--balance", "43", "--frh", "8", "--rrh", "30",
                            "--by", ANGLE, "-f", "json", "-o", str(out), "--write-failing"])
    doc = json.loads(r.stdout)["summary"]
    assert doc["achieved"]["balance"] == pytest.approx(43.0, abs=1e-3)
    assert doc["set_to"][ANGLE] == round(doc["set_to"][ANGLE], 1)  # on the crew's 0.1 deg
    assert doc["changes"][ANGLE] < 0  # less rear flap: the balance comes forward


def test_a_study_and_the_optimiser_vary_the_flap(s2):
    study = ridecalc.sweep(s2, vary={ANGLE: (8, 16, 2)}, time_domain=False)
    onset = study.column("onset_kph")
    assert len(onset) == 5 and np.all(np.diff(np.nan_to_num(onset, nan=999)) <= 0)  # more flap, earlier
    o = ridecalc.optimise(s2, {ANGLE: (6, 16, 1), "static_ride_height_mm.front": (14, 24, 1),
                               "static_ride_height_mm.rear": (35, 55, 1)}, budget=200, rule=Rule(time_domain=False))
    pick = o.extra["setup"]
    assert pick is not None and 6 <= pick.aero.wings[0].angle_deg <= 16
    assert ridecalc.judge(pick, time_domain=False).holds and o.summary["verdict"]["holds"]


def test_a_study_reports_a_tuning_peak_as_a_peak():
    """The sensitivity is each key's spread of the mean (and where it is highest), not a line's
    slope: an onset that peaks in the middle of a key's range reads as a large spread there."""
    from types import SimpleNamespace

    from ridecalc.analysis import study

    f = np.repeat(np.arange(4.0, 13.0), 3)              # a damper's frequency, 4-12 Hz
    m = np.tile([10.0, 20.0, 30.0], 9)                  # its mass
    onset = 300 - 4 * (f - 8) ** 2 + 0.1 * m            # peaks at 8 Hz
    res = SimpleNamespace(varied=np.column_stack([f, m]), varied_keys=["mass_damper.frequency_hz",
                                                                       "mass_damper.mass_kg"],
                          reach_kph=400.0, onset_kph=onset, ref_kph=[250.0], decision_kph=250.0,
                          downforce_n=np.full((f.size, 1), 9000.0))
    by = {(c.figure, c.key): c for c in study.sensitivity(res)}
    peak = by[("onset_kph", "mass_damper.frequency_hz")]
    assert peak.highest_at == pytest.approx(8.0, abs=1.0) and peak.spread > 50
    assert abs(peak.end_to_end) < 0.5 * peak.spread  # a line through it would say almost nothing
    assert by[("onset_kph", "mass_damper.mass_kg")].spread == pytest.approx(2.0, abs=1e-9)


def test_old_seed_spellings_still_work_with_a_note(tmp_path):
    r = runner.invoke(app, ["simulate", str(S2), "--seed", "3", "--seeds", "1", "--duration", "2"])
    assert r.exit_code == 0 and "--seed is now --road-seed" in r.stderr
    r = runner.invoke(app, ["simulate", str(S2), "--seed", "3", "--road-seed", "4", "--duration", "2"])
    assert r.exit_code == 2 and "one option" in r.stderr


def test_a_writing_command_writes_its_results_too(tmp_path):
    """-o by extension: the new setup (.yaml) and the results (.json) of one run."""
    new, res = tmp_path / "up.yaml", tmp_path / "up.json"
    r = runner.invoke(app, ["target", str(S2), "--at", "250", "--frh", "12", "--rrh", "34", "--balance", "41.9",
                            "--by", ANGLE, "-o", str(new), "-o", str(res)])
    assert r.exit_code == 0, r.output
    assert new.exists() and json.loads(res.read_text())["summary"]["verdict"]["holds"] is True


@pytest.mark.parametrize("wings, said", [
    ("[{name: flap, angle_deg: 2}]", "aero.wings.0.reference_angle_deg: required key is missing"),
    ("[{name: f, angle_deg: 2, reference_angle_deg: 0, czs: {b: [0, 1, 0]}}, "
     "{name: f, angle_deg: 1, reference_angle_deg: 0, cds: {b: [0, 1, 0]}}]", "each wing's name once"),
])
def test_a_wing_says_what_it_lacks(tmp_path, wings, said):
    p = tmp_path / "w.yaml"
    p.write_text(f"car: {S2}\naero: {{wings: {wings}}}\n")
    with pytest.raises(InputError) as exc:
        ridecalc.load_setup(p)
    assert said in exc.value.problems[0] and ".wing." not in exc.value.problems[0]


def test_a_misspelt_adjuster_step_is_refused(tmp_path):
    p = tmp_path / "a.yaml"
    p.write_text(f"car: {S2}\nadjusters: {{steps: {{static_ride_height_mm.frnt: 0.25}}}}\n")
    with pytest.raises(InputError) as exc:
        ridecalc.load_setup(p)
    assert "adjusters.steps.static_ride_height_mm.frnt: no such key" in exc.value.problems[0]


def test_write_failing_needs_a_setup_to_write():
    r = runner.invoke(app, ["target", str(S2), "--at", "250", "--frh", "12", "--write-failing"])
    assert r.exit_code == 2 and "needs -o NEW.yaml" in r.stderr
