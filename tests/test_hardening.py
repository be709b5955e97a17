"""Bad input of every kind gets exit 2 and one line naming the culprit, and nothing on stdout.

Each case runs the real console entry point in-process (``cli.main``), so usage errors go through
the same path as a user's shell. Plus: random plausible setups (motion-ratio tables included)
solve, runs are deterministic, and Ctrl-C never shows a traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIGS, ROOT, write_grid
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ridecalc import cli
from ridecalc.analysis import runs
from ridecalc.input.config import load_setup
from ridecalc.input.mapfile import read_map

CAR = CONFIGS / "gp2_car.yaml"
SETUP2 = CONFIGS / "setup2_porpoising.yaml"
BASE = f"car: {CAR}\nstatic_ride_height_mm: {{front: 14.0, rear: 35.0}}\n"


def _nest(dotted: str, value: str) -> str:
    """``a.b.c`` and a YAML value as one flow-style line: ``a: {b: {c: value}}``."""
    parts = dotted.split(".")
    text = value
    for p in reversed(parts[1:]):
        text = f"{{{p}: {text}}}"
    return f"{parts[0]}: {text}\n"


def run_cli(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line(code, out, err, culprit, expected_code=2):
    assert code == expected_code, err
    assert out == "", out
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error:") and "Traceback" not in err, err
    assert culprit.lower() in lines[0].lower(), (culprit, err)


# --- values in the YAML: every key that is a number, with values no car can have -------------
NUMERIC_KEYS = [
    "mass.total_kg", "mass.front_axle_share", "mass.unsprung_front_kg", "mass.cg_height_m",
    "mass.sprung_pitch_inertia_kg_m2", "wheelbase_m", "suspension.front.spring_n_per_mm",
    "suspension.rear.motion_ratio", "suspension.front.gas_preload_n", "suspension.rear.bump_stop.gap_mm",
    "suspension.front.damper.bump_n_s_per_mm", "suspension.front.droop_stop_n_per_mm", "tyres.front.camber_deg",
    "tyres.rear.pressure_bar", "tyres.front.radius_m", "aero.drag_height_m", "aero.floor_length_m",
    "aero.czs.reference_m2", "conditions.air_density_kg_m3", "top_speed_kph", "integration.step_s",
    "porpoising.rh_pp_mm", "sweep.balance_tolerance_pct", "plank.contact_stiffness_n_per_mm",
]
BAD_VALUES = [".nan", ".inf", "-.inf", "true", "1.0e+308", "abc"]
YAML_VALUE_CASES = [(k, v) for k in NUMERIC_KEYS for v in BAD_VALUES]
# values of the right type out of their physical range, and whole numbers that must be whole
YAML_RANGE_CASES = [
    ("mass.total_kg", "-700"), ("mass.front_axle_share", "1.5"), ("wheelbase_m", "0"),
    ("suspension.front.spring_n_per_mm", "-700"), ("suspension.rear.motion_ratio", "0"),
    ("tyres.front.camber_deg", "90"), ("top_speed_kph", "1.0e7"), ("integration.step_s", "1.0e-9"),
    ("road.roughness.seed", "-1"), ("road.roughness.seed", "1.5"), ("road.roughness.scale", "-0.1"),
    ("porpoising.cycles", "0"), ("porpoising.cycles", "2.5"), ("speeds_kph", "[0, .inf, 10]"),
    ("speeds_kph", "[0, 290, 0]"), ("speeds_kph", "[0, 600, 0.01]"), ("aero.wings", "[{quantity: czs, c: .nan}]"),
    ("tyres.front.t", "[.nan, 0, 0, 320, 0, 0, 0, 0]"), ("manoeuvre.duration_s", ".inf"),
    ("manoeuvre.duration_s", "4000"),
    ("suspension.front.motion_ratio", "[[0, 1.6], [0, 1.5]]"), ("suspension.front.motion_ratio", "[[0, 1.6], [30, -1]]"),
    ("sweep.reference_speeds_kph", "[]"), ("sweep.absolute", "3"), ("static_ride_height_mm.front", "-5"),
]


@pytest.mark.parametrize("key, value", YAML_VALUE_CASES + YAML_RANGE_CASES)
def test_bad_value_names_its_key(key, value, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    text = BASE
    if key.startswith("static_ride_height_mm"):
        text = f"car: {CAR}\nstatic_ride_height_mm: {{front: {value}, rear: 35.0}}\n"
    else:
        text += _nest(key, value)
    path.write_text(text)
    code, out, err = run_cli(["check", path], capsys)
    assert_one_line(code, out, err, key.split(".")[0])
    assert key.rsplit(".", 1)[-1] in err or key in err, err
    assert f"{path}:" in err


# --- whole files that are not what they should be ----------------------------------------------
def _alias_bomb() -> str:
    lines = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    return "\n".join(lines) + "\n"


YAML_FILE_CASES = {
    "nul byte": ("name: a\x00b\n", "not allowed"),
    "escape byte": ("name: a\x1bb\n", "not allowed"),
    "bad float tag": (BASE + "wheelbase_m: !!float abc\n", "abc"),
    "bad int tag": (BASE + "top_speed_kph: !!int 29x\n", "29x"),
    "bad timestamp": (BASE + "name: !!timestamp x\n", "timestamp"),
    "alias loop": (BASE + "road: &r {bumps: [*r]}\n", "loop"),
    "alias bomb": (_alias_bomb(), "aliases"),
    "duplicate key": (BASE + "top_speed_kph: 290\ntop_speed_kph: 300\n", "duplicate key"),
    "unknown key": (BASE + "top_sped_kph: 290\n", "top_sped_kph"),
    "unknown nested key": (BASE + "suspension: {front: {damper: {bump: 3}}}\n", "bump_n_s_per_mm"),
    "empty file": ("", "empty"),
    "list at top": ("- 1\n- 2\n", "mapping"),
    "bad indentation": (BASE + "mass:\n  total_kg: 700\n   cg_height_m: 0.3\n", "not valid YAML"),
    "tab indentation": (BASE + "mass:\n\ttotal_kg: 700\n", "not valid YAML"),
    "unclosed bracket": (BASE + "mass: {total_kg: 700\n", "not valid YAML"),
    "car not a name": ("car: [1, 2]\n", "car"),
    "car file missing": ("car: nowhere.yaml\n", "nowhere.yaml"),
    "missing static heights": (f"car: {CAR}\n", "static_ride_height_mm"),
    "key not a name": (BASE + "[a, b]: 1\n", "plain name"),
    "balance values kind": (BASE + "aero: {balance: {values: percent_of_reference}}\n", "aero.balance.values"),
    "percent without reference": (BASE + "aero: {czs: {reference_m2: null}}\n", "reference_m2"),
    "tyre without stiffness": (BASE + "tyres: {front: {t: [0, -1, 0, 320, 0, 0, 0, 0]}}\n", "tyres.front"),
    "front share too small": (BASE + "mass: {front_axle_share: 0.05}\n", "front_axle_share"),
    "third element overload": (BASE + "suspension: {front: {third_element: {spring_n_per_mm: 100, gap_mm: -400}}}\n",
                               "third_element.gap_mm"),
    "manoeuvre incomplete": (BASE + "manoeuvre: {type: ramp, from_kph: 100}\n", "manoeuvre"),
    "bump without place": (BASE + "road: {bumps: [{height_mm: 5, length_m: 1}]}\n", "road.bumps"),
    "output step below step": (BASE + "integration: {step_s: 0.001, output_step_s: 0.0001}\n", "output_step_s"),
    "quarter without floor": ("model: quarter_car\nmass: {sprung_kg: 150, unsprung_kg: 20}\n"
                              "suspension: {spring_n_per_mm: 120}\ntyre: {vertical_stiffness_n_per_mm: 300}\n"
                              "static_ride_height_mm: 30\naero: {upper_czs_m2: 0.4}\n", "aero.floor"),
}


@pytest.mark.parametrize("case", sorted(YAML_FILE_CASES))
def test_bad_yaml_file(case, tmp_path, capsys):
    text, culprit = YAML_FILE_CASES[case]
    path = tmp_path / "s.yaml"
    path.write_bytes(text.encode("utf-8"))
    code, out, err = run_cli(["check", path], capsys)
    assert_one_line(code, out, err, culprit)


def test_not_utf8_and_folder_and_missing(tmp_path, capsys):
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("name: caf\xe9\n".encode("latin-1"))
    for target, culprit in ((bad, "UTF-8"), (tmp_path, "folder"), (tmp_path / "none.yaml", "not found")):
        code, out, err = run_cli(["check", target], capsys)
        assert_one_line(code, out, err, culprit)


# --- aero-map and trace CSV files ----------------------------------------------------------------
GRID_HEAD = "frh\\rrh,10,20,30\n"
CSV_CASES = {
    "text cell": (GRID_HEAD + "0,1,2,x\n10,1,2,3\n", "x"),
    "ragged row": (GRID_HEAD + "0,1,2\n10,1,2,3\n", "ragged"),
    "repeated rrh": ("frh\\rrh,10,10,30\n0,1,2,3\n10,1,2,3\n", "repeated"),
    "unsorted rrh": ("frh\\rrh,30,20,10\n0,1,2,3\n10,1,2,3\n", "increase"),
    "repeated frh": (GRID_HEAD + "0,1,2,3\n0,1,2,3\n", "repeated"),
    "unsorted frh": (GRID_HEAD + "10,1,2,3\n0,1,2,3\n", "increase"),
    "huge cell": (GRID_HEAD + "0,1,2,1e308\n10,1,2,3\n", "plausible"),
    "nan cell": (GRID_HEAD + "0,1,2,nan\n10,1,2,3\n", "finite"),
    "inf axis": ("frh\\rrh,10,20,inf\n0,1,2,3\n10,1,2,3\n", "finite"),
    "one row": (GRID_HEAD + "0,1,2,3\n", "two FRH rows"),
    "only comments": ("# nothing here\n", "no data"),
    "too few rrh": ("frh\\rrh,10\n0,1\n10,1\n", "at least two RRH"),
    "tidy duplicate": ("frh_mm,rrh_mm,czs_m2\n0,10,1\n0,10,2\n5,20,3\n", "line 2"),
    "tidy text": ("frh_mm,rrh_mm,czs_m2\n0,10,1\n0,x,2\n", "rrh_mm"),
    "tidy ragged": ("frh_mm,rrh_mm,czs_m2\n0,10\n", "ragged"),
}


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_bad_map_file(case, tmp_path, capsys):
    text, culprit = CSV_CASES[case]
    path = tmp_path / "m.csv"
    path.write_text(text)
    code, out, err = run_cli(["map", path], capsys)
    assert_one_line(code, out, err, culprit)
    assert str(path) in err


@pytest.mark.parametrize("case, text, culprit", [
    ("floor unsorted", "rh_mm,czs_m2\n0,1\n10,2\n5,3\n20,4\n", "increase"),
    ("floor too short", "rh_mm,czs_m2\n0,1\n10,2\n", "at least"),
    ("floor columns", "h,c\n0,1\n10,2\n", "rh_mm"),
])
def test_bad_floor_map(case, text, culprit, tmp_path, capsys):
    floor = tmp_path / "floor.csv"
    floor.write_text(text)
    setup = tmp_path / "q.yaml"
    setup.write_text((CONFIGS / "quarter_static_floor.yaml").read_text().replace("../aero_maps/quarter_floor.csv",
                                                                                str(floor)))
    code, out, err = run_cli(["solve", setup], capsys)
    assert_one_line(code, out, err, culprit)


@pytest.mark.parametrize("trace, culprit", [
    ("time_s,speed_kph\n0,100\n1,-5\n", "negative"),
    ("time_s,speed_kph\n0,100\n0,120\n", "increase"),
    ("t,v\n0,100\n1,120\n", "time_s"),
])
def test_bad_speed_trace(trace, culprit, tmp_path, capsys):
    (tmp_path / "lap.csv").write_text(trace)
    setup = tmp_path / "s.yaml"
    setup.write_text(BASE + f"manoeuvre: {{type: csv, file: {tmp_path / 'lap.csv'}}}\n")
    code, out, err = run_cli(["simulate", setup], capsys)
    assert_one_line(code, out, err, culprit)


# --- command-line options ------------------------------------------------------------------------
S1 = CONFIGS / "setup1_baseline.yaml"
OPTION_CASES = [
    (["solve", S1, "--speeds", "nan"], "--speeds"), (["solve", S1, "--speeds", "0:inf:10"], "--speeds"),
    (["solve", S1, "--speeds", "300:0:10"], "below START"), (["solve", S1, "--speeds", "0:290:0"], "STEP"),
    (["solve", S1, "--speeds", "0:1e7:0.01"], "--speeds"), (["solve", S1, "--speeds", "0:10"], "--speeds"),
    (["solve", S1, "--speeds", "a,b"], "--speeds"), (["solve", S1, "--speeds", "-10,20"], "--speeds"),
    (["solve", S1, "--speeds", ","], "--speeds"),
    (["sweep", SETUP2, "--top-speed", "inf"], "--top-speed"), (["sweep", SETUP2, "--top-speed", "-1"], "--top-speed"),
    (["sweep", SETUP2, "--at", "nan"], "--at"), (["sweep", SETUP2, "--balance-tolerance", "nan"], "--balance-tolerance"),
    (["sweep", SETUP2, "--roughness", "nan"], "--roughness"), (["sweep", SETUP2, "--roughness", "-1"], "--roughness"),
    (["sweep", SETUP2, "--road-seed", "-1"], "--road-seed"), (["sweep", SETUP2, "--ref-speeds", ","], "--ref-speeds"),
    (["sweep", SETUP2, "--ref-speeds", "0,250"], "--ref-speeds"), (["sweep", SETUP2, "--front", "0:nan:1"], "--front"),
    (["sweep", SETUP2, "--rear", "0:10"], "--rear"), (["sweep", SETUP2, "--front", "10:0:2"], "--front"),
    (["simulate", SETUP2, "--duration", "inf"], "--duration"), (["simulate", SETUP2, "--duration", "0"], "--duration"),
    (["simulate", SETUP2, "--roughness", "nan"], "--roughness"),
    (["compare", S1, S1, "--fail-if", "a.downforce_250kph_n < 1e"], "--fail-if"),
    (["compare", S1, S1, "--fail-if", "a.downforce_250kph_n < ."], "--fail-if"),
    (["compare", S1, S1, "--fail-if", "a.downforce_250kph_n < 1-2"], "--fail-if"),
    (["compare", S1, S1, "--fail-if", "c.downforce_250kph_n < 1"], "--fail-if"),
    (["compare", S1, S1, "--fail-if", "a.nosuch < 1"], "nosuch"),
    (["compare", S1, S1, "--no-time-domain", "--fail-if", "b.td_onset_kph < 260"], "--time-domain"),
    (["map", ROOT / "aero_maps" / "gp2_czs.csv", "--at", "nan,nan"], "--at"),
    (["map", ROOT / "aero_maps" / "gp2_czs.csv", "--at", "10"], "--at"),
    (["map", ROOT / "aero_maps" / "gp2_czs.csv", "--fit", "spline"], "--fit"),
    (["solve", S1, "-f", "json", "-o", "x.csv"], "contradicts"), (["solve", S1, "-f", "xml"], "xml"),
    (["solve", S1, "--plot", "p.txt"], ".png"), (["solve", S1, "--bogus"], "--bogus"), (["solve"], "SETUP"),
    (["solve", S1, S1], "extra argument"), (["nosuchcommand"], "nosuchcommand"),
    (["sweep", CONFIGS / "quarter_dynamic.yaml", "--rear", "0:4:2"], "quarter car"),
]


@pytest.mark.parametrize("argv, culprit", OPTION_CASES, ids=[" ".join(map(str, a[2:] or a[:1])) for a, _ in OPTION_CASES])
def test_bad_option(argv, culprit, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(argv, capsys)
    assert_one_line(code, out, err, culprit)
    assert not any(tmp_path.iterdir()), "nothing is written on bad usage"


# --- the filesystem ------------------------------------------------------------------------------
def test_outputs_checked_before_any_work(tmp_path, capsys, monkeypatch):
    def no_work(*args, **kwargs):
        raise AssertionError("computed before the output was checked")

    from ridecalc.analysis import ride_height_sweep

    for target, name in ((runs, "solve"), (runs, "simulate"), (ride_height_sweep, "run")):
        monkeypatch.setattr(target, name, no_work)
    afile = tmp_path / "afile"
    afile.write_text("x")
    cases = [(["simulate", SETUP2, "-o", tmp_path / "nodir" / "t.csv"], "does not exist"),
             (["simulate", SETUP2, "-o", tmp_path / "t.txt"], ".csv or .json"),
             (["solve", S1, "-o", tmp_path], "folder"),
             (["solve", S1, "-o", afile / "x.csv"], "does not exist"),
             (["sweep", SETUP2, "--plot", tmp_path / "nodir" / "p.png"], "does not exist")]
    for argv, culprit in cases:
        code, out, err = run_cli(argv, capsys)
        assert_one_line(code, out, err, culprit)


def test_map_file_symlink_loop_and_folder(tmp_path, capsys):
    loop = tmp_path / "loop.csv"
    os.symlink(loop, loop)
    (tmp_path / "dir.csv").mkdir()
    for name, culprit in (("loop.csv", "loop.csv"), ("dir.csv", "dir.csv")):
        setup = tmp_path / "s.yaml"
        setup.write_text(BASE + f"aero: {{czs: {{file: {tmp_path / name}}}}}\n")
        code, out, err = run_cli(["solve", setup], capsys)
        assert_one_line(code, out, err, culprit)


def test_output_mode_follows_umask_and_existing_file(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        out = tmp_path / "a.csv"
        assert run_cli(["solve", S1, "-o", out], capsys)[0] == 0
        assert out.stat().st_mode & 0o777 == 0o644
        out.chmod(0o640)
        assert run_cli(["solve", S1, "-o", out], capsys)[0] == 0
        assert out.stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(old)


def test_solve_failure_prints_only_converged_rows_and_writes_nothing(tmp_path, capsys):
    # so soft a front spring that the floor lands on its plank: no equilibrium from some speed on
    setup = tmp_path / "soft.yaml"
    setup.write_text(BASE + "suspension: {front: {spring_n_per_mm: 100, bump_stop: null, gas_preload_n: 0}}\n"
                     "plank: {contact_stiffness_n_per_mm: 1.0e-3}\n")
    out = tmp_path / "t.csv"
    code, stdout, err = run_cli(["solve", setup, "-o", out], capsys)
    if code == 0:
        pytest.fail("the soft car was expected to bottom out")
    assert code == 3 and not out.exists() and "--partial" in err
    code, stdout, err = run_cli(["solve", setup, "-f", "csv"], capsys)
    assert code == 3 and "did not converge" in err
    rows = stdout.strip().splitlines()[1:]
    assert rows and all(r.split(",")[-1] == "true" for r in rows)  # every row shown converged


def test_physical_divergence_is_named(tmp_path, capsys):
    setup = tmp_path / "undamped.yaml"
    setup.write_text(SETUP2.read_text().replace("car: gp2_car.yaml", f"car: {CAR}") +
                     "suspension: {front: {damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}},\n"
                     "             rear: {damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}}}\n")
    code, out, err = run_cli(["simulate", setup], capsys)
    assert code == 3 and out == ""
    assert "half of it alike" in err and "unstable" in err


# --- random plausible setups, and determinism ----------------------------------------------------
@st.composite
def motion_ratio_table(draw):
    """A plausible tabled motion ratio: 2-4 rows 8 mm or more apart, MR 1.2-2.0 changing by at
    most 0.02 per mm of wheel travel (a linkage, not a cam)."""
    n = draw(st.integers(2, 4))
    w = sorted(draw(st.lists(st.sampled_from(range(0, 48, 8)), min_size=n, max_size=n, unique=True)))
    mr = [draw(st.floats(1.3, 1.9))]
    for a, b in zip(w, w[1:]):
        mr.append(float(np.clip(mr[-1] + draw(st.floats(-0.02, 0.02)) * (b - a), 1.2, 2.0)))
    return [[float(a), m] for a, m in zip(w, mr)]


@st.composite
def plausible_setup(draw, base):
    def unit(u):
        mr = draw(st.one_of(st.floats(1.2, 2.0), motion_ratio_table()))
        bs = u.bump_stop.model_copy(update={"gap_mm": draw(st.floats(-2.0, 8.0))})
        return u.model_copy(update={"motion_ratio": mr, "spring_n_per_mm": draw(st.floats(200, 1200)),
                                    "gas_preload_n": draw(st.floats(0, 800)), "bump_stop": bs})
    sus = base.suspension.model_copy(update={"front": unit(base.suspension.front), "rear": unit(base.suspension.rear)})
    rh = base.static_ride_height_mm.model_copy(update={"front": draw(st.floats(8, 30)), "rear": draw(st.floats(20, 60))})
    mass = base.mass.model_copy(update={"total_kg": draw(st.floats(600, 800)),
                                        "front_axle_share": draw(st.floats(0.40, 0.50))})
    return base.model_copy(update={"suspension": sus, "static_ride_height_mm": rh, "mass": mass})


_BASE2 = load_setup(SETUP2)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.large_base_example])
@given(st.lists(plausible_setup(_BASE2), min_size=50, max_size=50))
def test_random_plausible_setups_solve(setups):
    """500 random setups in all (10 batches of 50): each solves at every speed, or fails only where
    the car bottoms (plank on the ground or a bump stop compressed), and says so."""
    speeds = np.arange(0.0, 291.0, 10.0)
    _, res = runs.solve(setups, speeds)
    for b in np.where(~res.converged.all(axis=1))[0]:
        msg = runs.convergence_message(setups[b], res, int(b))
        assert "bottoms" in msg, msg


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 8), st.integers(3, 8), st.floats(50.0, 110.0), st.integers(0, 3), st.randoms())
def test_random_grid_maps_read_back(tmp_path_factory, nf, nr, level, holes, rnd):
    """A grid map with missing cells reads back its values and reports each missing cell."""
    frh = np.arange(nf) * 2.5
    rrh = 5.0 + np.arange(nr) * 5.0
    vals = level + np.add.outer(0.3 * frh, -0.1 * rrh) + np.array([[rnd.uniform(-1, 1) for _ in rrh] for _ in frh])
    cells = [(i, j) for i in range(nf) for j in range(nr)]
    gone = rnd.sample(cells, min(holes, len(cells) - 4))
    for i, j in gone:
        vals[i, j] = np.nan
    path = write_grid(tmp_path_factory.mktemp("map") / "m.csv", frh, rrh, vals)
    data = read_map(path)
    assert len(data.missing) == len(gone)
    assert {(m.frh_mm, m.rrh_mm) for m in data.missing} == {(frh[i], rrh[j]) for i, j in gone}
    np.testing.assert_allclose(np.sort(data.values), np.sort(vals[np.isfinite(vals)]), rtol=1e-11)


def test_runs_are_deterministic(capsys):
    first = run_cli(["simulate", SETUP2, "-f", "json"], capsys)
    second = run_cli(["simulate", SETUP2, "-f", "json"], capsys)
    assert first[0] == 0 and first[1] == second[1]
    a = run_cli(["sweep", SETUP2, "--no-time-domain", "-f", "csv"], capsys)
    b = run_cli(["sweep", SETUP2, "--no-time-domain", "-f", "csv"], capsys)
    assert a[0] == 0 and a[1] == b[1]


# --- signals -------------------------------------------------------------------------------------
@pytest.mark.parametrize("delay_s", [0.15, 0.3, 0.8])
def test_ctrl_c_never_shows_a_traceback(delay_s, tmp_path):
    out = tmp_path / "sweep.csv"
    # a shell's background job ignores SIGINT, and Python keeps an ignored SIGINT ignored: the
    # child gets the terminal's default, as a user's ridecalc at the prompt has
    proc = subprocess.Popen([sys.executable, "-m", "ridecalc", "sweep", str(SETUP2), "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay_s)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode in (130, -signal.SIGINT), (proc.returncode, stderr)
    assert "Traceback" not in stderr and stdout == ""
    assert not out.exists() and not list(tmp_path.glob(".sweep*"))


def test_an_interrupt_a_library_wrapped_is_still_an_interrupt(monkeypatch, capsys):
    """pydantic turns a Ctrl-C during its class set-up into a RuntimeError caused by the
    KeyboardInterrupt: that is an "interrupted" (130), not an internal error (70)."""
    from ridecalc import api

    def wrapped(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise RuntimeError("Error calling __set_name__ on 'PydanticDescriptorProxy'") from exc

    monkeypatch.setattr(api, "solve", wrapped)
    assert cli.main(["solve", str(SETUP2)]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "internal error" not in err


def test_a_ctrl_c_a_library_swallowed_still_stops_the_command(monkeypatch, tmp_path, capsys):
    """numba can catch a KeyboardInterrupt in a ctypes callback while it loads a kernel ("Exception
    ignored ..."): the command then finished with 0 and wrote its file (seen once with a cold
    cache). The handler remembers the Ctrl-C: exit 130, nothing written."""
    import signal

    from ridecalc import api, errors

    real = api.solve

    def swallowing(*args, **kwargs):
        try:
            signal.getsignal(signal.SIGINT)(signal.SIGINT, None)   # the handler cli.main installed
        except KeyboardInterrupt:
            pass                                                   # what numba's callback does
        return real(*args, **kwargs)

    monkeypatch.setattr(api, "solve", swallowing)
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # as at a prompt (a background job ignores it)
    try:
        out = tmp_path / "solve.csv"
        assert cli.main(["solve", str(SETUP2), "-o", str(out)]) == 130
        assert "interrupted" in capsys.readouterr().err
        assert not out.exists() and not list(tmp_path.iterdir())
        assert signal.getsignal(signal.SIGINT) is errors.on_interrupt
        # the next command in this process starts afresh
        monkeypatch.setattr(api, "solve", real)
        assert cli.main(["solve", str(SETUP2), "-o", str(out)]) == 0 and out.exists()
    finally:
        signal.signal(signal.SIGINT, previous)


# --- outputs never destroy inputs, inputs are regular files (#22) ---------------------------------
def _copy_bundle(tmp_path):
    """The bundled car, setups and maps in a folder of the test's own (they get overwritten there if
    the protection fails, never in the repository)."""
    import shutil

    for name in ("configs", "aero_maps"):
        shutil.copytree(ROOT / name, tmp_path / name)
    return tmp_path / "configs", tmp_path / "aero_maps"


def test_an_output_that_is_an_input_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    configs, maps = _copy_bundle(tmp_path)
    setup, car, czs = configs / "setup1_baseline.yaml", configs / "gp2_car.yaml", maps / "gp2_czs.csv"
    link = tmp_path / "link.csv"
    link.symlink_to(czs)  # an input reached through a link is still that input
    before = {p: p.read_bytes() for p in (setup, car, czs)}
    monkeypatch.setattr(runs, "solve", lambda *a, **k: pytest.fail("computed before the output was checked"))
    cases = [(["solve", setup, "-o", setup], "setup1_baseline.yaml"),
             (["check", setup, "-o", car], "gp2_car.yaml"),
             (["solve", setup, "-o", czs], "is an input"),
             (["solve", setup, "-o", link], "is an input"),
             (["map", czs, "-o", czs], "is an input"),
             (["map", setup, "--export", maps / "gp2_cds.csv"], "is an input"),
             (["solve", configs / "setup3_raised_5_10.yaml", "-o", configs / "setup2_porpoising.yaml"],
              "setup2_porpoising.yaml")]  # #3 names #2 in its car: chain
    for argv, culprit in cases:
        code, out, err = run_cli(argv, capsys)
        assert_one_line(code, out, err, culprit)
    assert {p: p.read_bytes() for p in before} == before


def test_a_link_is_written_through_and_a_pipe_is_fed(tmp_path, capsys):
    real = tmp_path / "real.csv"
    real.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    assert run_cli(["solve", S1, "--speeds", "100", "-o", link], capsys)[0] == 0
    assert link.is_symlink() and real.read_text().startswith("speed_kph")
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE, text=True)
    assert run_cli(["solve", S1, "--speeds", "100", "-o", fifo], capsys)[0] == 0
    assert reader.communicate(timeout=30)[0].startswith("speed_kph")
    assert fifo.is_fifo()  # still the pipe, not a file put in its place


def test_dev_stdout_is_written_to_not_replaced(tmp_path):
    res = subprocess.run([sys.executable, "-m", "ridecalc", "solve", str(S1), "--speeds", "100", "-f", "csv",
                          "-o", "/dev/stdout"], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "RIDECALC_NO_SERVER": "1"})
    assert res.returncode == 0 and res.stdout.startswith("speed_kph"), res.stderr
    assert os.path.islink("/dev/stdout")


@pytest.mark.parametrize("target, culprit", [("results/", "expected a file name"),
                                             ("out.parquet", ".parquet"),
                                             ("a" * 300 + ".csv", "too long")])
def test_output_names_that_cannot_be_written(tmp_path, capsys, target, culprit):
    code, out, err = run_cli(["solve", S1, "-o", tmp_path / target if target != "results/" else
                              str(tmp_path) + "/results/"], capsys)
    assert_one_line(code, out, err, culprit)
    assert list(tmp_path.iterdir()) == []


def test_inputs_must_be_regular_files(tmp_path, capsys):
    fifo = tmp_path / "map.csv"
    os.mkfifo(fifo)  # nobody writes to it: a read would wait forever
    (tmp_path / "s.yaml").write_text(BASE + f"aero: {{czs: {{file: {fifo}}}}}\n")
    (tmp_path / "z.yaml").write_text(BASE + "aero: {czs: {file: /dev/zero}}\n")
    os.mkfifo(tmp_path / "setup.yaml")
    cases = [(["solve", "/dev/zero"], "character device"),
             (["solve", tmp_path / "setup.yaml"], "FIFO"),
             (["solve", tmp_path / "s.yaml"], "aero.czs.file"),
             (["solve", tmp_path / "z.yaml"], "aero.czs.file"),
             (["map", fifo], "FIFO"),
             (["lap", S1, "--track", "/dev/zero", "--no-time-domain"], "character device")]
    for argv, culprit in cases:
        t0 = time.monotonic()
        code, out, err = run_cli(argv, capsys)
        assert_one_line(code, out, err, culprit)
        assert time.monotonic() - t0 < 60  # refused, not read until memory or patience runs out


def test_a_map_too_large_is_refused_by_its_size(tmp_path, capsys, monkeypatch):
    from ridecalc.input import mapfile, safefile

    big = tmp_path / "big.csv"
    big.write_text("frh\\rrh," + ",".join(str(r) for r in range(3000)) + "\n" +
                   "".join(f"{f}," + ",".join(["100"] * 3000) + "\n" for f in range(700)))
    code, out, err = run_cli(["map", big], capsys)
    assert_one_line(code, out, err, "cells")
    assert mapfile.MAX_CELLS < 3001 * 701
    monkeypatch.setattr(safefile, "MAX_DATA_BYTES", 1000)
    code, out, err = run_cli(["map", big], capsys)
    assert_one_line(code, out, err, "MB")


def test_another_users_link_in_a_shared_folder_is_not_written_through(tmp_path, capsys):
    import shutil
    import tempfile

    if os.geteuid() != 0 or shutil.which("runuser") is None:
        pytest.skip("needs root and runuser to plant a link as a second user (nobody)")
    precious = tmp_path / "precious"
    precious.write_text("keep\n")
    shared = Path(tempfile.mkdtemp(prefix="rc-"))
    shared.chmod(0o1777)  # like /tmp
    link = shared / "results.csv"
    subprocess.run(["runuser", "-u", "nobody", "--", "ln", "-s", str(precious), str(link)], check=True)
    code, out, err = run_cli(["solve", S1, "--speeds", "100", "-o", link], capsys)
    assert_one_line(code, out, err, "another user's")
    assert precious.read_text() == "keep\n"
    mine = shared / "mine.csv"
    mine.symlink_to(tmp_path / "mine_real.csv")  # this user's own link there is written through
    assert run_cli(["solve", S1, "--speeds", "100", "-o", mine], capsys)[0] == 0
    assert (tmp_path / "mine_real.csv").read_text().startswith("speed_kph")


def test_dash_is_stdout_and_dev_shm_is_a_folder_like_any(capsys, tmp_path):
    code, out, err = run_cli(["solve", S1, "--speeds", "100", "-f", "csv", "-o", "-"], capsys)
    assert code == 0 and not (Path.cwd() / "-").exists()
    if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK):
        target = Path(tempfile_name("/dev/shm"))
        try:
            assert run_cli(["solve", S1, "--speeds", "100", "-o", target], capsys)[0] == 0
            assert target.read_text().startswith("speed_kph")
        finally:
            target.unlink(missing_ok=True)


def tempfile_name(folder: str) -> str:
    import tempfile

    fd, name = tempfile.mkstemp(dir=folder, suffix=".csv")
    os.close(fd)
    os.unlink(name)
    return name


def test_malformed_text_inputs_are_one_line_errors(tmp_path, capsys):
    huge = tmp_path / "huge_field.csv"
    huge.write_text("frh_mm,rrh_mm,czs_m2\n1,2," + "x" * 140_000 + "\n")
    nul = tmp_path / "nul.csv"
    nul.write_bytes(b"frh_mm,rrh_mm,czs_m2\n1,2,\x003\n")
    bad_name = tmp_path / "n.yaml"
    bad_name.write_text(BASE + 'aero: {czs: {file: "a\\0b.csv"}}\n')
    for argv, culprit in ((["map", huge], "field larger"), (["map", nul], "NUL"),
                          (["check", bad_name], "aero.czs.file")):
        code, out, err = run_cli(argv, capsys)
        assert_one_line(code, out, err, culprit)


# --- the bad inputs found by the trust review (#23) ------------------------------------------------
def _deep_yaml(tmp_path, name, body):
    path = tmp_path / name
    path.write_text(f"car: {CAR}\nstatic_ride_height_mm: {{front: 14.0, rear: 35.0}}\n" + body)
    return path


def test_yaml_nested_3000_deep_is_refused(tmp_path, capsys):
    block = "".join(" " * i + "a:\n" for i in range(3000)) + " " * 3000 + "b: 1\n"
    for path in (_deep_yaml(tmp_path, "block.yaml", block),
                 _deep_yaml(tmp_path, "bumps.yaml", "road: {bumps: " + "[" * 3000 + "]" * 3000 + "}\n"),
                 _deep_yaml(tmp_path, "flow.yaml", "x: " + "{a: " * 40 + "1" + "}" * 40 + "\n")):
        code, out, err = run_cli(["check", path], capsys)
        assert_one_line(code, out, err, "nested")


@pytest.mark.parametrize("argv, culprit", [
    (["sweep", SETUP2, "--vary", "suspension.rear.spring_n_per_mm=0:1e308:1e-308", "--no-time-domain"], "--vary"),
    (["sweep", SETUP2, *[a for k in ("spring_n_per_mm", "gas_preload_n", "spring_preload_n") for axle in
                         ("front", "rear") for a in ("--vary", f"suspension.{axle}.{k}=1:256:1")],
      "--vary", "mass.total_kg=600:855:1", "--vary", "wheelbase_m=1:256:1", "--no-time-domain"], "more than 100000"),
    (["simulate", SETUP2, "--duration", "1e-9"], "--duration"),
    (["map", ROOT / "aero_maps" / "gp2_czs.csv", "--at", "1e300,1e300"], "--at"),
])
def test_options_found_bad_this_time(argv, culprit, capsys):
    code, out, err = run_cli(argv, capsys)
    assert_one_line(code, out, err, culprit)


def test_too_short_a_manoeuvre_is_refused(tmp_path, capsys):
    path = tmp_path / "short.yaml"
    path.write_text(f"car: {SETUP2}\nmanoeuvre: {{type: constant, speed_kph: 200, duration_s: 0.001}}\n")
    code, out, err = run_cli(["simulate", path], capsys)
    assert_one_line(code, out, err, "manoeuvre.duration_s")


def _aer(tmp_path, edit):
    sys.path.insert(0, str(ROOT / "tests"))
    from test_data_import import _aer_text

    tables = {"FRONT_DOWNFORCE": np.array([[4000.0, 4100.0], [3900.0, 4000.0]]),
              "REAR_DOWNFORCE": np.full((2, 2), 5000.0), "DRAG": np.full((2, 2), 2000.0)}
    path = tmp_path / "car.aer"
    path.write_text(edit(_aer_text(np.array([10.0, 20.0]), np.array([30.0, 50.0]), tables)))
    return path


def test_an_aer_with_a_second_drag_block_or_negative_drag_is_refused(tmp_path, capsys):
    twice = _aer(tmp_path, lambda t: t + t[t.index("$------------------------------------------------DRAG"):])
    code, out, err = run_cli(["map", twice, "--fit", "linear"], capsys)
    assert_one_line(code, out, err, "a second [DRAG] block")
    negative = _aer(tmp_path, lambda t: t[:t.index("[DRAG]")] + t[t.index("[DRAG]"):].replace("\t2000", "\t-2000"))
    code, out, err = run_cli(["map", negative, "--fit", "linear"], capsys)
    assert_one_line(code, out, err, "negative")


def test_a_log_with_a_channel_twice_or_no_units_row_is_refused(tmp_path, capsys):
    from ridecalc.input.mapfile import read_log

    rows = ['"Format","MoTeC CSV File"', '"Venue","Sakhir"', "", '"Time","Speed","Speed"', '"s","km/h","km/h"',
            '"0.0","100","101"', '"0.1","100","101"']
    (tmp_path / "twice.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(Exception, match="two channels are named 'Speed'"):
        read_log(tmp_path / "twice.csv")
    no_units = rows[:3] + ['"Time","Speed","RHF"'] + rows[5:]
    (tmp_path / "nounits.csv").write_text("\n".join(no_units) + "\n")
    with pytest.raises(Exception, match="no row of units"):
        read_log(tmp_path / "nounits.csv")


def test_duplicate_points_with_rbf_smoothing_0_are_named():
    from ridecalc.errors import InputError
    from ridecalc.input.mapfile import MapData
    from ridecalc.physics import aero

    f, r = np.meshgrid(np.arange(0, 25, 5.0), np.arange(20, 60, 10.0), indexing="ij")
    f, r = np.append(f.ravel(), 5.0), np.append(r.ravel(), 30.0)  # a run list may repeat a point
    data = MapData("runs.csv", f, r, 3 + 0.01 * f + 0.001 * np.arange(f.size))
    with pytest.raises(InputError, match="FRH 5, RRH 30 mm is given 2 times.*smoothing > 0"):
        aero.fit_rbf(data, aero.FitChoice("rbf", smoothing=0.0))
    assert aero.fit_rbf(data, aero.FitChoice("rbf", smoothing=0.1)) is not None


def test_huge_files_of_keys_or_digits_are_named(tmp_path, capsys):
    many = tmp_path / "many.yaml"
    many.write_text(BASE + "x: {" + ",".join(f"k{i}: 1" for i in range(200_000)) + "}\n")
    code, out, err = run_cli(["check", many], capsys)
    assert_one_line(code, out, err, "more than 100000 values")
    assert "aliases (*name) are expanded" not in err
    digits = tmp_path / "digits.yaml"
    digits.write_text(BASE + "top_speed_kph: " + "9" * 100_001 + "\n")
    code, out, err = run_cli(["check", digits], capsys)
    assert_one_line(code, out, err, "top_speed_kph")
    assert len(err) < 400 and "100001 characters" in err


def test_an_invisible_character_in_a_key_is_shown(tmp_path, capsys):
    path = tmp_path / "zw.yaml"
    path.write_text(BASE + "mass: {total\u200b_kg: 700}\n")
    code, out, err = run_cli(["check", path], capsys)
    assert code == 2 and "U+200B (ZERO WIDTH SPACE)" in err and "\u200b" not in err


def test_a_missing_file_with_a_newline_in_its_name_is_one_line(tmp_path, capsys):
    code, out, err = run_cli(["solve", str(tmp_path / "no\nsuch.yaml")], capsys)
    assert_one_line(code, out, err, "no\\nsuch.yaml")


def test_ctrl_c_while_the_package_loads_is_interrupted_not_a_traceback():
    # the package's first step (the kernel cache's set-up) is where a Ctrl-C lands: load that module on
    # its own, make it raise as a Ctrl-C would, then import the package as the console command does
    code = ("import sys, importlib.util; sys.argv[0] = 'ridecalc'\n"
            f"spec = importlib.util.spec_from_file_location('ridecalc.kernel_cache', {str(ROOT / 'ridecalc' / 'kernel_cache.py')!r})\n"
            "k = importlib.util.module_from_spec(spec); spec.loader.exec_module(k)\n"
            "sys.modules['ridecalc.kernel_cache'] = k\n"
            "def stop(version):\n    raise KeyboardInterrupt\n"
            "k.install = stop\nimport ridecalc")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 130 and res.stderr == "interrupted\n", res.stderr
