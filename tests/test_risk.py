"""The probability of porpoising: the ``uncertainty:`` section, ``ridecalc risk`` and its API."""

from __future__ import annotations

import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.cli import app

runner = CliRunner()
S2 = CONFIGS / "setup2_porpoising.yaml"


def _setup(tmp_path, body: str, name: str = "u.yaml"):
    p = tmp_path / name
    p.write_text(f"car: {S2}\nuncertainty:\n{body}\n")
    return p


@pytest.mark.parametrize("body, said", [
    ("  suspension.front.sprin_n_per_mm: {sd: 3}", "uncertainty.suspension.front.sprin_n_per_mm: no such key"),
    ("  name: {sd: 1}", "uncertainty.name: not a number"),
    ("  static_ride_height_mm.front: {tolerance: -0.5}", "uncertainty.static_ride_height_mm.front.tolerance"),
    ("  static_ride_height_mm.front: {sd: 0}", "uncertainty.static_ride_height_mm.front.sd"),
    ("  static_ride_height_mm.front: {sd: 1, tolerance: 0.5}", "exactly one of sd, sd_pct, tolerance"),
    ("  groups: [{keys: [static_ride_height_mm.front, static_ride_height_mm.rear], covariance: [[1, 2], [2, 1]]}]",
     "not positive definite"),
    ("  groups: [{keys: [static_ride_height_mm.front, static_ride_height_mm.rear], covariance: [[1, 0.2], [0.1, 1]]}]",
     "not symmetric"),
    ("  static_ride_height_mm.front: {sd: 1}\n  groups: [{keys: [static_ride_height_mm.front, "
     "static_ride_height_mm.rear], covariance: [[1, 0.2], [0.2, 1]]}]", "named more than once: static_ride_height_mm.front"),
])
def test_bad_uncertainty_is_one_line_exit_2(tmp_path, body, said):
    r = runner.invoke(app, ["check", str(_setup(tmp_path, body))])
    assert r.exit_code == 2, r.output
    assert said in r.stderr and "Traceback" not in r.stderr


def test_check_shows_the_distributions(tmp_path):
    p = _setup(tmp_path, "  static_ride_height_mm.front: {tolerance: 0.5}\n  suspension.rear.spring_n_per_mm: {sd_pct: 3}")
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 0, r.output
    assert "uniform 14 +- 0.5" in r.stdout and "normal 500, sd 15 (3 %)" in r.stdout
