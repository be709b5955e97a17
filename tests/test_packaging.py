"""What a team installing the package gets: version in one place, licence, examples, caches that
follow the source, and a CI recipe that runs as written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml
from conftest import ROOT

import ridecalc
from ridecalc import cli, examples, kernel_cache


def test_version_in_one_place():
    text = (ROOT / "pyproject.toml").read_text()
    assert 'dynamic = ["version"]' in text and 'attr = "ridecalc.install.VERSION"' in text
    assert f"## {ridecalc.__version__}" in (ROOT / "CHANGELOG.md").read_text()
    assert "MIT License" in (ROOT / "LICENSE").read_text()


def test_examples_copy_and_refuse_to_overwrite(tmp_path, capsys):
    dest = tmp_path / "my"
    assert cli.main(["examples", str(dest)]) == 0
    assert (dest / "configs" / "setup2_porpoising.yaml").is_file()
    assert (dest / "aero_maps" / "gp2_czs.csv").is_file() and (dest / "ci" / "setup-check.yml").is_file()
    assert (dest / "tutorial.ipynb").is_file() and (dest / "configs" / "logs" / "synthetic_straightline.csv").is_file()
    capsys.readouterr()
    assert cli.main(["examples", str(dest)]) == 2
    assert "--force" in capsys.readouterr().err
    assert cli.main(["examples", str(dest), "--force"]) == 0
    assert cli.main(["check", str(dest / "configs" / "setup2_porpoising.yaml")]) == 0


def test_cache_is_keyed_on_the_source(tmp_path):
    """Edit a copy of the package: the kernels compile afresh and the result follows the edit."""
    pkg = tmp_path / "src" / "ridecalc"
    import shutil

    shutil.copytree(ROOT / "ridecalc", pkg, ignore=shutil.ignore_patterns("__pycache__", "examples"))
    env = dict(os.environ, PYTHONPATH=str(pkg.parent), XDG_CACHE_HOME=str(tmp_path / "cache"))
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("RIDECALC_CACHE_DIR", None)
    env.pop("_RIDECALC_CACHE_ROOT", None)
    # an editable install's import hook would win over PYTHONPATH: drop it, so the copy is imported
    probe = ("import sys; sys.meta_path[:] = [m for m in sys.meta_path if 'editable' not in repr(m)]; "
             "import ridecalc, numpy as np; from ridecalc.physics.forces import wheel_force; "
             "from ridecalc.physics.elements import MotionRatio; "
             "import ridecalc.physics.car as c; corner = np.zeros((1, 1), c.CORNER); sp = corner['spring']; "
             "sp['k'] = 1e5; sp['d_bump'] = 0.001; sp['e1'] = 1e6; sp['k_stop'] = 1e7; "
             "d = np.zeros((1, 1, 2 * c.W_GRID_N)); d[0, 0] = MotionRatio.constant(1.0).deflection_table(); "
             "assert ridecalc.__file__.startswith(sys.argv[1]), ridecalc.__file__; "
             "print(ridecalc.KERNEL_CACHE_DIR); print(wheel_force(corner[0, 0], d[0, 0], 0.002)[0])")

    def run():
        out = subprocess.run([sys.executable, "-c", probe, str(pkg)], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        folder, force = out.stdout.split()
        return Path(folder), float(force)

    dir1, f1 = run()
    assert str(dir1).startswith(str(tmp_path / "cache" / "ridecalc"))
    assert run() == (dir1, f1)  # warm: same folder, same answer
    elements = pkg / "physics" / "elements.py"
    text = elements.read_text()
    assert "    f = ((((e4 * x) + e3) * x + e2) * x + e1) * x\n" in text
    elements.write_text(text.replace("    f = ((((e4 * x) + e3) * x + e2) * x + e1) * x\n",
                                     "    f = 2.0 * ((((e4 * x) + e3) * x + e2) * x + e1) * x\n"))
    dir2, f2 = run()
    assert dir2 != dir1
    # spring 1e5 N/m x 2 mm = 200 N; bump stop 1e6 N/m x 1 mm past contact = 1000 N, doubled by the edit
    assert abs(f1 - 1200.0) < 1e-6 and abs(f2 - 2200.0) < 1e-6


def test_cache_clear(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RIDECALC_CACHE_DIR", str(tmp_path / "c"))
    ours = tmp_path / "c" / "0.2.0-0123456789abcdef"
    ours.mkdir(parents=True)
    (ours / "k.nbi").write_text("")
    (tmp_path / "c" / "other").mkdir()
    assert kernel_cache.cache_root() == tmp_path / "c"
    assert cli.main(["cache", "clear"]) == 0
    assert not ours.exists() and (tmp_path / "c" / "other").exists()
    assert "removed 1 files" in capsys.readouterr().err


def test_ci_recipe_runs_as_written(tmp_path):
    """The example workflow's steps, run by bash in a copy of the examples (the install step is
    the runner's: here ridecalc is already installed)."""
    recipe = yaml.safe_load((ROOT / "examples" / "ci" / "setup-check.yml").read_text())
    examples.copy(tmp_path)
    env = dict(os.environ, **recipe["variables"], PATH=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    (tmp_path / ".venv" / "bin" / "activate").write_text("")  # the runner's venv is this one
    for step in recipe["steps"]:
        if step["name"] == "install":
            continue
        out = subprocess.run(["bash", "-euo", "pipefail", "-c", step["run"]], cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
    assert (tmp_path / recipe["artifacts"]["paths"][0]).read_text().startswith("figure")


def test_the_compile_aside_process_compiles_the_signatures_a_run_uses():
    """The zero-run calls of ridecalc.analysis.precompile must hit the signatures of a real run,
    or the second process would compile kernels nobody loads: after both, one signature each."""
    from ridecalc.analysis import porpoising, precompile, runs, simulation
    from ridecalc.input.config import load_setup
    from ridecalc.physics.dynamics import integrate

    precompile.time_domain_kernels()
    runs.simulate([load_setup(ROOT / "configs" / "setup2_porpoising.yaml")], seeds=1)
    for kernel in (integrate, simulation.settle_runs, runs._lerp, porpoising._sosfilt_rows, porpoising._upward_crossings,
                   porpoising._cycle_extremes, porpoising._max_running_mean):
        assert len(kernel.signatures) == 1, (kernel.__name__, kernel.signatures)


def test_the_lap_kernels_compiled_aside_are_the_ones_a_lap_uses():
    from ridecalc.analysis import lap_time, precompile
    from ridecalc.analysis import point_mass_lap as lapmod
    from ridecalc.input.config import load_setup

    precompile.lap_kernels()
    s = load_setup(ROOT / "configs" / "setup1_baseline.yaml")
    lapmod.lap(lap_time.track_of(s), lap_time.lap_car(s))
    for kernel in (lapmod._corner_limits, lapmod._passes):
        assert len(kernel.signatures) == 1, (kernel.__name__, kernel.signatures)


def test_a_cold_time_domain_command_compiles_aside(monkeypatch):
    calls = []
    monkeypatch.setattr(kernel_cache, "is_cold", lambda folder: True)
    monkeypatch.setattr(kernel_cache, "compile_aside", lambda: calls.append(1))
    for argv, expected in ((["check", "nowhere.yaml"], 0), (["sweep", "nowhere.yaml", "--no-time-domain"], 0),
                           (["simulate", "nowhere.yaml"], 1), (["sweep", "nowhere.yaml"], 1)):
        calls.clear()
        monkeypatch.setattr(sys, "argv", ["ridecalc", *argv])
        assert cli.main(argv) == 2  # the file is not there: the command itself fails
        assert len(calls) == expected, argv
