"""The command line as a user runs it: exit codes, stdout vs stderr, files."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc import __version__
from ridecalc.cli import app

runner = CliRunner()
S1 = str(CONFIGS / "setup1_baseline.yaml")
S2 = str(CONFIGS / "setup2_porpoising.yaml")


def test_solve_table_goes_to_stdout():
    r = runner.invoke(app, ["solve", S1])
    assert r.exit_code == 0
    assert "frh_mm" in r.stdout and "balance_front_pct" in r.stdout
    assert r.stdout.count("\n") > 30
    assert r.stderr == ""


def test_solve_csv_file_is_whole_and_readable(tmp_path):
    out = tmp_path / "out.csv"
    r = runner.invoke(app, ["solve", S2, "--format", "csv", "-o", str(out)])
    assert r.exit_code == 0
    assert r.stdout == ""
    assert "wrote" in r.stderr
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 30 and rows[0]["speed_kph"] == "0.0" and rows[-1]["speed_kph"] == "290.0"
    assert float(rows[-1]["frh_mm"]) < float(rows[0]["frh_mm"])
    assert not list(tmp_path.glob(".*tmp"))


def test_solve_json_and_speed_list():
    r = runner.invoke(app, ["solve", S1, "--speeds", "100,200", "-f", "json"])
    doc = json.loads(r.stdout)
    assert [row["speed_kph"] for row in doc["rows"]] == [100.0, 200.0]
    assert doc["summary"]["bump_front_from_kph"] == 200.0


def test_quiet_silences_messages(tmp_path):
    r = runner.invoke(app, ["--quiet", "solve", S1, "-o", str(tmp_path / "x.json")])
    assert r.exit_code == 0 and r.stderr == ""
    assert json.loads((tmp_path / "x.json").read_text())["rows"]


@pytest.mark.parametrize("args", [["solve", S1, "--speeds", "0:300:0"], ["solve", S1, "--speeds", "fast"],
                                  ["solve", "nowhere.yaml"], ["solve", S1, "--format", "xml"],
                                  ["map", str(CONFIGS / "../aero_maps/gp2_czs.csv"), "--at", "1"], ["bogus"]])
def test_bad_usage_exits_2(args):
    r = runner.invoke(app, args)
    assert r.exit_code == 2
    assert "Traceback" not in r.output


def test_no_output_file_is_left_on_failure(tmp_path):
    out = tmp_path / "out.csv"
    r = runner.invoke(app, ["solve", "nowhere.yaml", "-o", str(out)])
    assert r.exit_code == 2 and not out.exists()


def test_non_convergence_exits_3(monkeypatch):
    from ridecalc.analysis import quasistatic

    real = quasistatic.solve_batch

    def broken(*args):
        real(*args)
        args[-1][..., quasistatic.C["converged"]] = 0.0

    monkeypatch.setattr(quasistatic, "solve_batch", broken)
    r = runner.invoke(app, ["solve", S1])
    assert r.exit_code == 3
    assert "did not converge" in r.stderr


def test_internal_error_exits_70_without_traceback(monkeypatch):
    from ridecalc.analysis import runs

    monkeypatch.setattr(runs, "solve", lambda *a, **k: 1 / 0)
    r = runner.invoke(app, ["solve", S1])
    assert r.exit_code == 70
    assert "internal error" in r.stderr and "Traceback" not in r.stderr


def test_check_and_map():
    r = runner.invoke(app, ["check", S1])
    assert r.exit_code == 0
    assert "derived.front.static_tyre_load_n" in r.stdout
    assert "missing value at FRH 5 mm, RRH 30 mm" in r.stderr
    r = runner.invoke(app, ["map", S1, "--at", "14,35"])
    assert r.exit_code == 0 and "value at FRH 14 RRH 35" in r.stdout


def test_python_m_and_version():
    out = subprocess.run([sys.executable, "-m", "ridecalc", "--version"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == f"ridecalc {__version__}"
    out = subprocess.run([sys.executable, "-m", "ridecalc", "solve", S1, "--speeds", "0:20:10", "-f", "csv"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.startswith("speed_kph,frh_mm")


def test_map_of_a_tidy_file_reports_each_quantity(tmp_path):
    lines = ["frh_mm,rrh_mm,czs_m2,cds_m2"]
    for f in (0.0, 5.0, 10.0, 15.0, 20.0):
        for r in (10.0, 20.0, 30.0, 40.0):
            lines.append(f"{f},{r},{3.0 - 0.02 * f + 0.01 * r},{1.0 + 0.001 * r}")
    (tmp_path / "t.csv").write_text("\n".join(lines) + "\n")
    r = runner.invoke(app, ["map", str(tmp_path / "t.csv"), "--at", "10,25", "-f", "json"])
    assert r.exit_code == 0
    rows = json.loads(r.stdout)["rows"]
    at = {row["map"]: row["value"] for row in rows if row["item"].startswith("value at")}
    assert at["czs_m2"] == pytest.approx(3.0 - 0.2 + 0.25) and at["cds_m2"] == pytest.approx(1.025)


def test_seed_and_roughness_options_change_the_road():
    base = runner.invoke(app, ["simulate", S2, "-f", "json", "--seeds", "1"])
    other = runner.invoke(app, ["simulate", S2, "-f", "json", "--seed", "2", "--seeds", "1"])
    smooth = runner.invoke(app, ["simulate", S2, "-f", "json", "--roughness", "0"])
    summ = [json.loads(r.stdout)["summary"] for r in (base, other, smooth)]
    assert summ[0]["onset_kph"] != summ[1]["onset_kph"]
    assert summ[0]["seeds"] == summ[1]["seeds"] == 1
    assert summ[2]["onset_kph"] is None     # nothing excites the mode on a perfectly smooth road
    assert summ[2]["seeds"] == 1            # one road: a smooth road has no seeds to vary


def test_quarter_car_trace_has_its_own_columns(tmp_path):
    out = tmp_path / "q.csv"
    r = runner.invoke(app, ["simulate", str(CONFIGS / "quarter_dynamic.yaml"), "--duration", "2", "-o", str(out),
                            "-f", "json"])
    assert r.exit_code == 0
    summary = json.loads(r.stdout)["summary"]
    assert "rh_pp_mm" in summary and "pitch_pp_deg" not in summary and "rrh_pp_mm" not in summary
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["time_s", "speed_kph", "rh_mm", "downforce_n", "accel_vertical_g", "susp_travel_mm",
                             "tyre_defl_mm", "tyre_load_n", "plank_force_n"]
    # it starts on its quasi-static equilibrium at 100 kph
    from ridecalc.analysis import runs
    from ridecalc.input.config import load_setup

    b, res = runs.solve([load_setup(CONFIGS / "quarter_dynamic.yaml")], [100.0])
    travel_mm = (res["w"][0, 0] - b.col("w_static", 0)[0]) * 1e3
    assert float(rows[0]["susp_travel_mm"]) == pytest.approx(travel_mm, abs=1e-6)


def test_global_flags_after_the_subcommand(capsys):
    from ridecalc import cli

    assert cli.hoist_global_flags(["check", "s.yaml", "--quiet"]) == ["--quiet", "check", "s.yaml"]
    assert cli.hoist_global_flags(["map", "--", "-q"]) == ["map", "--", "-q"]
    assert cli.main(["check", S2, "-q"]) == 0
    assert capsys.readouterr().err == ""          # quiet: not even the map's warning


def test_a_cold_cache_says_it_compiles(tmp_path, monkeypatch, capsys):
    """Once, on stderr, only when the kernel folder has no compiled kernel yet."""
    import ridecalc
    from ridecalc import cli, kernel_cache

    assert kernel_cache.is_cold(tmp_path)
    monkeypatch.setattr(ridecalc, "KERNEL_CACHE_DIR", tmp_path)
    assert cli.main(["check", S2]) == 0
    assert "compiling the numerical kernels once" in capsys.readouterr().err
    (tmp_path / "x.nbi").write_text("")
    assert not kernel_cache.is_cold(tmp_path)
    assert cli.main(["check", S2]) == 0
    assert "compiling" not in capsys.readouterr().err


def test_map_of_a_floor_file_and_of_a_quarter_car():
    r = runner.invoke(app, ["map", str(CONFIGS.parent / "aero_maps" / "quarter_floor.csv"), "--at", "15", "-f", "json"])
    assert r.exit_code == 0, r.output
    rows = {row["item"]: row["value"] for row in json.loads(r.stdout)["rows"]}
    assert rows["peak_rh_mm"] == pytest.approx(15.0, abs=0.3) and rows["peak_czs_m2"] == pytest.approx(0.85, abs=0.002)
    assert rows["value at RH 15"] == pytest.approx(0.85, abs=1e-9)       # a spline passes through its points
    assert rows["stall_side_max_slope_m2_per_mm"] > 0 > rows["attached_side_min_slope_m2_per_mm"]
    r = runner.invoke(app, ["map", str(CONFIGS / "quarter_static_floor.yaml"), "-f", "json"])
    assert r.exit_code == 0 and json.loads(r.stdout)["rows"][0]["map"] == "floor"


def test_map_of_a_setup_takes_the_fit_option():
    args = ["map", S2, "--at", "5,30", "-f", "json"]
    fits = {}
    for fit in ("polynomial", "cubic"):
        rows = json.loads(runner.invoke(app, args + ["--fit", fit]).stdout)["rows"]
        fits[fit] = {(row["map"], row["item"]): row["value"] for row in rows}
    assert fits["polynomial"][("czs", "fit")] == "polynomial" and fits["cubic"][("czs", "fit")] == "cubic"
    assert fits["cubic"][("czs", "fit_max_residual")] < 1e-9 < fits["polynomial"][("czs", "fit_max_residual")]


def test_check_shows_what_the_run_uses():
    """A quarter car on a csv speed trace: no ramp fields left from its car file, no sweep section,
    no tyre pressure beside a vertical stiffness."""
    r = runner.invoke(app, ["check", str(CONFIGS / "quarter_damping_up_bump.yaml"), "-f", "json"])
    assert r.exit_code == 0
    keys = {row["key"] for row in json.loads(r.stdout)["rows"]}
    assert "manoeuvre.file" in keys and "manoeuvre.from_kph" not in keys and "manoeuvre.duration_s" not in keys
    assert not any(k.startswith("sweep.") for k in keys)
    assert "tyre.vertical_stiffness_n_per_mm" in keys and "tyre.pressure_bar" not in keys


def test_table_decimals_follow_the_unit():
    from ridecalc.output import report

    assert report._cell(0.009826, "pitch_pp_deg", {}) == "0.010"
    assert report._cell(9.589, "frh_pp_mm", {}) == "9.59" and report._cell(28.33, "rrh_pp_mm", {}) == "28.33"
    assert report._cell(7646.2, "mean_downforce_n", {}) == "7646"
