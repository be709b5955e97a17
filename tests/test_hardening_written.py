"""Hardening III (#39), items 6, 10, 11 and 12: a setup written through a link loads where it lands;
every error names the file that holds the key, its line and the key; a budget larger than the
optimiser's space searches the whole space; a process substitution as an input is a FIFO, refused."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import pytest
import yaml
from conftest import CONFIGS, ROOT

import ridecalc
from ridecalc import cli
from ridecalc.errors import InputError
from ridecalc.output import setupfile

S1 = CONFIGS / "setup1_baseline.yaml"
S2 = CONFIGS / "setup2_porpoising.yaml"


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# --- 6: relative paths from the file actually written ---------------------------------------------
def test_target_through_a_link_writes_a_setup_that_loads_where_it_lands(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub" / "deeper").mkdir(parents=True)
    link, real = tmp_path / "new.yaml", tmp_path / "sub" / "deeper" / "real.yaml"
    link.symlink_to("sub/deeper/real.yaml")
    code, out, err = run(["target", S2, "--at", "250", "--frh", "12", "--rrh", "34", "--balance", "41.9", "--by",
                          "aero.wings.0.angle_deg", "-o", "new.yaml"], capsys)
    assert code == 0 and "holds the rule" in out, err
    assert link.is_symlink() and real.is_file()
    doc = yaml.safe_load(real.read_text())
    assert (real.parent / doc["car"]).resolve() == S2.resolve()  # from sub/deeper, not from the link's folder
    s = ridecalc.load_setup(real)
    assert (s.static_ride_height_mm.front, s.static_ride_height_mm.rear) == \
        (doc["static_ride_height_mm"]["front"], doc["static_ride_height_mm"]["rear"])


def test_a_written_setups_files_are_relative_to_the_file_written(tmp_path):
    """A key holding a file (calibrate's manoeuvre with its log) is written relative to the file
    written, through a chain of two links, and loads as the same file."""
    s = ridecalc.load_setup(CONFIGS / "setup1_logged.yaml")
    log = s.manoeuvre.file
    assert os.path.isabs(log)  # a loaded setup's files are absolute
    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "hop.yaml").symlink_to("a/b/real.yaml")
    (tmp_path / "out.yaml").symlink_to("hop.yaml")
    setupfile.write_changes(tmp_path / "out.yaml", CONFIGS / "setup1_logged.yaml", s, ["manoeuvre"], "test")
    real = tmp_path / "a" / "b" / "real.yaml"
    doc = yaml.safe_load(real.read_text())
    assert not os.path.isabs(doc["manoeuvre"]["file"]) and not os.path.isabs(doc["car"])
    again = ridecalc.load_setup(real)
    assert again.manoeuvre.file == log and again.manoeuvre == s.manoeuvre
    assert setupfile.written_folder(tmp_path / "out.yaml") == real.parent


# --- 10: the file that holds the key, its line, the key ------------------------------------------
@pytest.fixture
def bundle(tmp_path):
    """The bundled car and setup #1 in a folder of their own, the maps beside them as links."""
    (tmp_path / "configs").mkdir()
    (tmp_path / "aero_maps").symlink_to(ROOT / "aero_maps")
    (tmp_path / "configs" / "tracks").symlink_to(CONFIGS / "tracks")
    for f in ("gp2_car.yaml", "setup1_baseline.yaml"):
        shutil.copy(CONFIGS / f, tmp_path / "configs" / f)
    return tmp_path / "configs"


def _edit(path: Path, old: str, new: str) -> int:
    """Replace the first ``old`` (a whole line's start when it starts with a newline); the line it stood on."""
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))
    return text[: text.index(old)].count("\n") + 1


def _one_error(capsys, setup: Path) -> str:
    code, out, err = run(["check", setup], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0][len("error: "):]


def test_a_car_without_tyres_is_told_in_the_car_file(bundle, capsys):
    car = bundle / "gp2_car.yaml"
    text = car.read_text()
    car.write_text(re.sub(r"\ntyres:.*\n.*\n.*\n", "\n", text))
    first_key = next(i for i, line in enumerate(car.read_text().splitlines(), 1) if line and line[0] not in "# ")
    msg = _one_error(capsys, bundle / "setup1_baseline.yaml")
    assert msg.startswith(f"{car}:{first_key}: tyres: required key is missing"), msg
    assert "looked for in" in msg and "setup1_baseline.yaml" in msg.split("missing", 1)[1]


def test_a_key_missing_from_a_section_a_setup_overrides_is_told_where_the_car_gives_the_section(bundle, capsys):
    car = bundle / "gp2_car.yaml"
    line = _edit(car, "    spring_n_per_mm: 700", "    # no spring") - 1
    assert car.read_text().splitlines()[line - 1].rstrip() == "  front:"  # suspension.front, in the car file
    setup = bundle / "s.yaml"
    setup.write_text("car: setup1_baseline.yaml\nsuspension: {front: {damper: {bump_n_s_per_mm: 3, "
                     "rebound_n_s_per_mm: 3}}}\n")
    msg = _one_error(capsys, setup)
    assert msg.startswith(f"{car}:{line}: suspension.front.spring_n_per_mm: required key is missing"), msg


def test_a_setups_own_missing_key_is_told_in_the_setup(bundle, capsys):
    setup = bundle / "s.yaml"
    setup.write_text("car: gp2_car.yaml\n")
    msg = _one_error(capsys, setup)
    assert msg == f"{setup}:1: static_ride_height_mm: required key is missing", msg


@pytest.mark.parametrize("t", ["[0, 0, 0, 0, 0, 0, 0, 0]", "[0, 0.0125, 0, -320, 0, 0, -2.2e-4, 0]"])
def test_a_tyre_law_without_stiffness_names_its_coefficients(bundle, capsys, t):
    car = bundle / "gp2_car.yaml"
    line = _edit(car, "t: [0, 0.0125, 0, 340, 0, 0, -2.2e-4, 0]", f"t: {t}")  # the rear tyre
    msg = _one_error(capsys, bundle / "setup1_baseline.yaml")
    assert msg.startswith(f"{car}:{line}: tyres.rear.t: the tyre's radial stiffness (Eq. 15) is not positive"), msg


def test_a_negative_heave_inerter_names_its_key_in_either_file(bundle, capsys):
    car = bundle / "gp2_car.yaml"
    line = _edit(car, "    spring_n_per_mm: 700", "    third_element: {spring_n_per_mm: 0, inerter_kg: -5}\n"
                                               "    spring_n_per_mm: 700")
    msg = _one_error(capsys, bundle / "setup1_baseline.yaml")
    assert msg.startswith(f"{car}:{line}: suspension.front.third_element.inerter_kg: "), msg
    assert "greater than or equal to 0" in msg and "-5" in msg
    car.write_text((CONFIGS / "gp2_car.yaml").read_text())
    setup = bundle / "s.yaml"
    setup.write_text("car: setup1_baseline.yaml\nsuspension:\n  rear:\n    third_element:\n"
                     "      spring_n_per_mm: 0\n      inerter_kg: -0.5\n")
    msg = _one_error(capsys, setup)
    assert msg.startswith(f"{setup}:6: suspension.rear.third_element.inerter_kg: "), msg
    with pytest.raises(InputError) as exc:  # the API's error lists the same line
        ridecalc.load_setup(setup)
    assert exc.value.problems == [msg]


# --- 11: a budget larger than the space searches the whole space ------------------------------------
def test_a_budget_larger_than_the_space_searches_it_whole_and_picks_the_brute_forces_point(capsys):
    keys = ["--vary", "static_ride_height_mm.front=12,14,16", "--vary", "static_ride_height_mm.rear=33,35,37"]
    code, out, err = run(["optimise", S1, *keys, "--budget", "100000", "--no-time-domain", "-f", "json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert any("search: the whole space of 9 points was searched" in n for n in doc["notes"]), doc["notes"]
    assert doc["summary"]["evaluations"] == 9 and doc["summary"]["generations"] == 0
    code, out, err = run(["sweep", S1, *keys, "--no-time-domain", "-f", "json"], capsys)
    assert code == 0, err
    grid = json.loads(out)["summary"]
    assert grid["points"] == 9
    best = doc["summary"]["best"]["values"]
    assert (best["static_ride_height_mm.front"], best["static_ride_height_mm.rear"]) == \
        (grid["recommended_static_ride_height_mm.front"], grid["recommended_static_ride_height_mm.rear"])


def test_only_a_space_of_steps_and_catalogues_within_the_budget_is_searched_whole():
    """A continuous key has no whole; a catalogue space past the budget is still searched by
    differential evolution, on the catalogue's values only."""
    from ridecalc.analysis import optimiser, study

    grid = optimiser._Variables(study.factors_from({"a": [1, 2, 3], "b": (1, 5, 1)}))
    assert optimiser.whole_space(grid) == 15
    loose = optimiser._Variables(study.factors_from({"a": [1, 2, 3], "b": (1, 5)}))
    assert optimiser.whole_space(loose) == 0
    cat = [450.0, 500.0, 575.0, 650.0]  # 6 x 4 = 24 points, budget 20
    r = ridecalc.optimise(S2, {"static_ride_height_mm.front": (14, 24, 2), "suspension.rear.spring_n_per_mm": cat},
                          budget=20, seed=7, time_domain=False)
    o = r.data
    assert o.space == 0 and "whole space" not in "\n".join(r.notes) and len(o.history) > 1
    assert set(o.final.varied[1:, 1]) <= set(cat) and set(o.final.varied[1:, 0]) <= {14.0, 16.0, 18.0, 20.0, 22.0, 24.0}


# --- 12: a process substitution is a FIFO, refused as an input ----------------------------------
def test_a_process_substitution_as_an_input_is_refused_and_the_readme_says_so(capsys):
    r, w = os.pipe()  # what `<(...)` hands a command: /dev/fd/N, a pipe
    try:
        os.write(w, S1.read_bytes()[:1000])
        os.close(w)
        w = None
        code, out, err = run(["check", f"/dev/fd/{r}"], capsys)
    finally:
        os.close(r)
        if w is not None:
            os.close(w)
    assert code == 2 and out == "" and "FIFO" in err and "regular file" in err, err
    readme = (ROOT / "README.md").read_text()
    at = readme.index("`check <(...)`")
    assert "FIFO" in readme[at:at + 300] and "regular file" in readme[at:at + 300]


def test_the_report_goes_to_stdout_with_o_dash(capfd):
    """#39 item 8: `report -o -` is stdout, as its help and the README say (it was refused for its
    extension)."""
    from ridecalc import cli

    code = cli.main(["report", str(CONFIGS / "setup1_baseline.yaml"), "--no-time-domain", "-o", "-"])
    out, err = capfd.readouterr()
    assert code == 0, err
    assert out.startswith("<!DOCTYPE html>") and out.rstrip().endswith("</html>")


def test_a_full_disk_prints_no_results(tmp_path, capfd):
    """#39 item 7: on a full disk (a link to /dev/full: every write is ENOSPC) simulate -o and
    target -o fail with exit 2 and print no results as if they had succeeded."""
    from ridecalc import cli

    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    trace = tmp_path / "trace.csv"
    trace.symlink_to("/dev/full")
    code = cli.main(["simulate", str(CONFIGS / "setup1_baseline.yaml"), "--duration", "2", "-o", str(trace)])
    out, err = capfd.readouterr()
    assert code == 2 and out == "" and "error:" in err, (code, out, err)
    new = tmp_path / "new.yaml"
    new.symlink_to("/dev/full")
    code = cli.main(["target", str(CONFIGS / "setup2_porpoising.yaml"), "--at", "250", "--frh", "12", "--rrh", "34",
                     "--balance", "41.9", "--by", "aero.wings.0.angle_deg", "-o", str(new)])
    out, err = capfd.readouterr()
    assert code == 2 and out == "" and "error:" in err, (code, out, err)


def test_calibrate_says_its_warnings_on_stderr_in_every_format(tmp_path, capfd):
    """#39 item 9: the warning that what is left is systematic (the sign of a unit slip) reaches
    stderr with -f csv and -f json too, not only in the table."""
    from ridecalc import cli

    args = ["calibrate", str(CONFIGS / "setup1_logged.yaml"), "--fit", "aero.correlation.czs_scale",
            "--fit", "log.frh_offset_mm"]
    for fmt in ("csv", "json"):
        code = cli.main(args + ["-f", fmt])
        out, err = capfd.readouterr()
        assert code == 0 and "warning: what is left is systematic" in err, (fmt, err)
