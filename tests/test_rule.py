"""One rule, one verdict (#33): the Rule's bounds and defaults in one place, the commands that
decide asking the same verdict, written setups carrying it, figures that never round across the
threshold they are judged against."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CONFIGS
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import ridecalc
from ridecalc import cli
from ridecalc.analysis import adjust, calibration, verdict
from ridecalc.analysis.setups import with_values
from ridecalc.analysis.wording import sides
from ridecalc.cli import app
from ridecalc.errors import InputError
from ridecalc.input.rule import Rule

S2 = CONFIGS / "setup2_porpoising.yaml"
runner = CliRunner()


# --- the Rule -------------------------------------------------------------------------------------
def test_a_rule_takes_what_it_leaves_open_from_the_setup(tmp_path):
    """A field left None is the setup's: its top speed and its sweep: section (whose new keys
    margin_kph, rh_tolerance_mm and min_clearance_mm the rule reads); given ones win."""
    s = ridecalc.load_setup(S2)
    r = Rule().of(s)
    assert (r.top_speed_kph, r.margin_kph, r.rh_tolerance_mm, r.balance_tolerance_pct, r.min_clearance_mm) == \
        (290.0, 10.0, 1.0, 1.0, 0.0)
    assert r.decision_kph == 250.0 and r.speeds_kph == [150.0, 250.0, 290.0] and r.clear_kph == 300.0
    p = tmp_path / "m.yaml"
    p.write_text(f"car: {S2}\nsweep: {{margin_kph: 25, rh_tolerance_mm: 0.5}}\n")
    own = ridecalc.load_setup(p)
    assert Rule().of(own).clear_kph == 315.0 and Rule().of(own).rh_tolerance_mm == 0.5
    assert Rule(margin_kph=5).of(own).clear_kph == 295.0


@pytest.mark.parametrize("field, value, cli_said, api_said", [
    ("top_speed_kph", 0.0, "--top-speed 0: expected a number > 0", "rule top_speed_kph 0: expected a number > 0"),
    ("margin_kph", float("nan"), "--margin-kph nan", "rule margin_kph nan"),
    ("rh_tolerance_mm", 51.0, "--rh-tolerance-mm 51: expected a number >= 0 and <= 50", "rule rh_tolerance_mm 51"),
    ("min_clearance_mm", -60.0, "--min-clearance-mm -60", "rule min_clearance_mm -60"),
    ("objective", "fastest", "--objective 'fastest'", "rule objective 'fastest'"),
])
def test_the_bounds_are_the_rules_wherever_it_is_built(field, value, cli_said, api_said):
    with pytest.raises(InputError, match=api_said.replace("(", r"\(")):
        Rule.build(**{field: value})
    with pytest.raises(InputError, match=cli_said.replace("(", r"\(")):
        Rule.build(flags=True, **{field: value})
    with pytest.raises(InputError, match=api_said):
        ridecalc.sweep(S2, time_domain=False, **{field: value})


def test_the_api_takes_a_rule_or_its_fields_and_they_agree():
    a = ridecalc.sweep(S2, time_domain=False, rule=Rule(margin_kph=15, rh_tolerance_mm=0.5))
    b = ridecalc.sweep(S2, time_domain=False, margin_kph=15, rh_tolerance_mm=0.5)
    assert a.to_rows() == b.to_rows() and a.data.rule == b.data.rule and a.data.rule.clear_kph == 305.0
    c = ridecalc.sweep(S2, rule=Rule(margin_kph=15, time_domain=False), margin_kph=10)  # keywords on top
    assert c.data.rule.margin_kph == 10 and c.data.rule.time_domain is False


def test_the_cli_margin_comes_from_the_sweep_section_unless_given(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(f"car: {S2}\nsweep: {{margin_kph: 20}}\n")
    r = runner.invoke(app, ["sweep", str(p), "--no-time-domain", "-f", "json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["summary"]["margin_kph"] == 20
    r = runner.invoke(app, ["sweep", str(p), "--no-time-domain", "-f", "json", "--margin-kph", "5"])
    assert json.loads(r.stdout)["summary"]["margin_kph"] == 5


# --- one verdict -------------------------------------------------------------------------------
def test_judge_is_the_sweeps_check():
    """The sweep's pick holds by judge; the base (porpoising from 249 kph) does not, for the same
    reason the sweep gives it."""
    sw = ridecalc.sweep(S2, time_domain=False)
    res = sw.data
    pick = with_values(res.base, {"static_ride_height_mm.front": res.frh_mm[res.best],
                                         "static_ride_height_mm.rear": res.rrh_mm[res.best]}, "pick")
    r = Rule(time_domain=False)
    v_pick, v_base = verdict.judge([pick, res.base], r, base=res.base)
    assert v_pick.holds and v_pick.why == "holds"
    assert not v_base.holds and v_base.code == "onset" and v_base.why == res.ruled_out_detail[res.base_index]
    assert ridecalc.judge(S2, time_domain=False).line().startswith("fails the rule (linear only, 300 kph needed)")


@pytest.fixture(scope="module")
def s18_42(tmp_path_factory):
    p = tmp_path_factory.mktemp("rule") / "s18_42.yaml"
    p.write_text(f"car: {S2}\nname: '#2 at 18/42'\nstatic_ride_height_mm: {{front: 18, rear: 42}}\n")
    return p


ISSUE_VARY = ["suspension.rear.spring_n_per_mm=300:1000:50", "static_ride_height_mm.front=10:26:1"]


def test_the_optimiser_finds_the_brute_force_pick_the_issue_lost(s18_42):
    """#33's case: the best screened finalist 1000/19 was moved to 1000/18 (a key set back to the
    base's), whose -1/-1 mm neighbour porpoises from 299.94 kph, and the final checks then ruled it
    out (no pick for seeds 1 and 3, 700/20 for seed 2). The sweep over the same 255 points and the
    optimiser with seeds 1 and 2 now give the same point, and it holds."""
    brute = ridecalc.sweep(s18_42, vary=ISSUE_VARY, decision_kph=250, time_domain=False).data
    want = tuple(brute.varied[brute.best])
    assert want == (1000.0, 19.0)
    for seed in (1, 2):
        o = ridecalc.optimise(s18_42, ISSUE_VARY, decision_kph=250, time_domain=False, budget=200, seed=seed)
        assert tuple(o.data.values(o.data.best)) == want, seed
        assert o.summary["verdict"]["holds"] is True
        assert o.summary["best"]["downforce_n"] == pytest.approx(brute.downforce_n[brute.best, 1], rel=1e-12)
        # the finalists the final checks ruled out say so at the precision that shows the side
        whys = [f["why"] for f in o.summary["finalists"]]
        assert not any("from 300 kph" in w for w in whys)


def test_a_search_in_which_nothing_holds_lists_its_finalists(s18_42, tmp_path):
    """A margin no setup of the space reaches: no pick, exit 1 with -o (nothing written), and the
    best finalists' values and reasons in the notes and the JSON."""
    out = tmp_path / "best.yaml"
    r = runner.invoke(app, ["optimise", str(s18_42), *[a for v in ISSUE_VARY for a in ("--vary", v)],
                            "--no-time-domain", "--budget", "40", "--margin-kph", "200", "-f", "json", "-o", str(out)])
    assert r.exit_code == 1 and not out.exists(), r.output
    doc = json.loads(r.stdout)
    fin = doc["summary"]["finalists"]
    assert doc["summary"]["best"] is None and len(fin) >= 2 and not any(f["holds"] for f in fin)
    assert all(set(f["values"]) == {"suspension.rear.spring_n_per_mm", "static_ride_height_mm.front"} for f in fin)
    assert all(f["why"] for f in fin[1:])
    assert any(n.startswith("  finalist 1 (suspension.rear.spring_n_per_mm ") for n in doc["notes"])
    assert doc["summary"]["verdict"]["holds"] is False


def test_an_optimised_setup_is_written_with_its_verdict_and_settable_values(s18_42, tmp_path):
    """A continuous key (LO:HI) is searched on the crew's step of its kind (0.1 mm), so the point
    judged is the point written; the file's comment carries the verdict."""
    out = tmp_path / "best.yaml"
    r = runner.invoke(app, ["optimise", str(s18_42), "--vary", "static_ride_height_mm.front=10:26",
                            "--vary", "suspension.rear.spring_n_per_mm=300:1000:50",
                            "--no-time-domain", "--budget", "60", "-o", str(out), "-f", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)["summary"]
    v = doc["best"]["values"]["static_ride_height_mm.front"]
    assert v == round(v, 1) and "# verdict: holds the rule" in out.read_text()
    assert ridecalc.judge(ridecalc.load_setup(out), time_domain=False).holds


def test_a_ci_gate_on_an_onset_sees_the_rules_range(s18_42, tmp_path):
    """#2 at 18/43 mm porpoises from 291 kph: over the top speed (290), under top speed + margin.
    compare analysed to 290 and called it 'none'; now to 300, so the gate fails; a gate beyond
    what was analysed is an error that says so."""
    b = tmp_path / "s18_43.yaml"
    b.write_text(f"car: {S2}\nname: '#2 at 18/43'\nstatic_ride_height_mm: {{front: 18, rear: 43}}\n")
    base = ["compare", str(S2), str(b), "--no-time-domain", "--speeds", "250"]
    r = runner.invoke(app, base + ["--fail-if", "b.stability_onset_kph < 300"])
    assert r.exit_code == 1 and "--fail-if holds: b.stability_onset_kph < 300" in r.output, r.output
    stab = ridecalc.stability(b, speeds_kph=range(0, 301, 10))
    cmp = ridecalc.compare(S2, b, speeds_kph=[250], time_domain=False)
    onset = cmp.to_pandas().set_index("figure").loc["stability_onset_kph", "b"]
    assert onset == pytest.approx(stab.summary["onset_kph"], abs=1e-9) and 290 < onset < 300  # one figure
    assert cmp.to_pandas().set_index("figure").loc["holds_rule", "b"] == 0.0
    r = runner.invoke(app, ["compare", str(CONFIGS / "setup4_raised_10_20.yaml"), str(S2), "--no-time-domain",
                            "--speeds", "250", "--fail-if", "a.stability_onset_kph < 400"])
    assert r.exit_code == 2 and "found no onset up to" in r.output and "is not known" in r.output


# --- written setups and the crew's steps -------------------------------------------------------
def test_steps_default_by_kind_and_the_car_overrides_them(tmp_path):
    s = ridecalc.load_setup(S2)
    assert adjust.step_of(s, "static_ride_height_mm.front") == 0.1
    assert adjust.step_of(s, "suspension.rear.spring_n_per_mm") == 1.0
    assert adjust.step_of(s, "aero.correlation.czs_scale") != adjust.step_of(s, "aero.correlation.czs_scale")  # NaN
    assert adjust.to_step(17.16398625, 0.1) == 17.2 and adjust.to_step(14.92330205, 0.25) == 15.0
    p = tmp_path / "a.yaml"
    p.write_text(f"car: {S2}\nadjusters: {{steps: {{static_ride_height_mm.front: 0.25}}}}\n")
    own = ridecalc.load_setup(p)
    new, steps = adjust.rounded(own, ["static_ride_height_mm.front", "static_ride_height_mm.rear"])
    assert new.static_ride_height_mm.front == 14.0 and [r.step for r in steps] == [0.25, 0.1]
    moved = with_values(own, {"static_ride_height_mm.front": 17.16398625}, "x")
    new, _ = adjust.rounded(moved, ["static_ride_height_mm.front"])
    assert new.static_ride_height_mm.front == 17.25


# --- calibrate: what it will not write ----------------------------------------------------------
def _log(path, t, speed, frh, rrh, units=("km/h", "mm", "mm")):
    rows = ['"Time","Ground Speed","Ride Height Front","Ride Height Rear"', '"s",' + ",".join(f'"{u}"' for u in units)]
    rows += [f"{a:.3f},{b:.5f},{c:.6f},{d:.6f}" for a, b, c, d in zip(t, speed, frh, rrh)]
    path.write_text("\n".join(rows) + "\n")
    return path


def _setup_of(tmp_path, log):
    p = tmp_path / "logged.yaml"
    p.write_text(f"car: {CONFIGS / 'setup1_baseline.yaml'}\nname: logged\nmanoeuvre: {{type: log, file: {log}, "
                 "speed: Ground Speed, frh: Ride Height Front, rrh: Ride Height Rear}\n")
    return p


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    base = ridecalc.load_setup(CONFIGS / "setup1_baseline.yaml")
    t, v = calibration.straight_line_speeds()
    return base, t, calibration.synthetic_run(base, t, v, 0.0, 0.0, noise_mm=0.3, seed=1)


def test_a_log_in_metres_labelled_mm_is_a_unit_error(straight, tmp_path):
    _, t, ch = straight
    log = _log(tmp_path / "m.csv", t, ch["speed_kph"], ch["frh_mm"] / 1000, ch["rrh_mm"] / 1000)
    out = tmp_path / "new.yaml"
    r = runner.invoke(app, ["calibrate", str(_setup_of(tmp_path, log)), "--fit", "aero.correlation.czs_scale",
                            "-o", str(out)])
    assert r.exit_code == 2 and not out.exists()
    assert "'Ride Height Front'" in r.output and "cannot be millimetres" in r.output and "Traceback" not in r.output


def test_a_speed_in_kph_labelled_m_per_s_is_a_unit_error(straight, tmp_path):
    _, t, ch = straight
    log = _log(tmp_path / "v.csv", t, ch["speed_kph"], ch["frh_mm"], ch["rrh_mm"], units=("m/s", "mm", "mm"))
    r = runner.invoke(app, ["calibrate", str(_setup_of(tmp_path, log)), "--fit", "aero.correlation.czs_scale"])
    assert r.exit_code == 2 and "'Ground Speed'" in r.output and "over twice the car's top speed" in r.output


def test_a_fit_that_determined_nothing_is_not_written(straight, tmp_path):
    """A constant-speed log cannot tell the downforce's scale and the rear spring from the logger's
    offsets (four keys, two ride heights at one speed): they are undetermined, and -o writes nothing (exit 1) unless --write-failing, whose file says why."""
    base, t, _ = straight
    v = np.full(t.size, 200 / 3.6)
    ch = calibration.synthetic_run(base, t, v, 0.0, 0.0, noise_mm=0.3, seed=2)
    log = _log(tmp_path / "c.csv", t, ch["speed_kph"], ch["frh_mm"], ch["rrh_mm"])
    p, out = _setup_of(tmp_path, log), tmp_path / "new.yaml"
    fit = ["--fit", "aero.correlation.czs_scale", "--fit", "suspension.rear.spring_n_per_mm",
           "--fit", "log.frh_offset_mm", "--fit", "log.rrh_offset_mm"]
    r = runner.invoke(app, ["calibrate", str(p), *fit, "-o", str(out)])
    assert r.exit_code == 1 and not out.exists(), r.output
    assert "not written" in r.output and ("undetermined" in r.output or "end of its range" in r.output)
    r = runner.invoke(app, ["calibrate", str(p), *fit, "-o", str(out), "--write-failing"])
    assert r.exit_code == 1 and out.exists()
    assert "# written with --write-failing although" in out.read_text()
    assert "# verdict: " in out.read_text()


# --- reasons at the threshold --------------------------------------------------------------------
def test_a_figure_is_printed_on_its_side_of_the_threshold():
    assert sides(299.94, 300) == "299.9" and sides(300.06, 300) == "300.1" and sides(249.4, 300) == "249"
    assert sides(300.0, 300) == "300" and sides(1.004, 1.0, 2) == "1.004"


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False), st.floats(-1e4, 1e4, allow_nan=False), st.integers(0, 2))
def test_the_printed_figure_never_crosses_its_threshold(value, threshold, decimals):
    shown = float(sides(value, threshold, decimals))
    if abs(value - threshold) > 1e-6:
        assert (shown < threshold) == (value < threshold) and (shown > threshold) == (value > threshold)


def test_cli_rule_options_are_one_validated_rule():
    """The sweep and the optimiser refuse a bad rule option with the Rule's bounds, before any work."""
    for cmd in (["sweep", str(S2)], ["optimise", str(S2), "--vary", "static_ride_height_mm.front=10:20:1"]):
        r = runner.invoke(app, cmd + ["--rh-tolerance-mm", "60"])
        assert r.exit_code == 2 and "--rh-tolerance-mm 60: expected a number >= 0 and <= 50" in r.output
    assert cli.main(["optimise", str(S2), "--vary", "static_ride_height_mm.front=10:20:1", "--road-seed", "-1"]) == 2
