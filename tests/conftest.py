"""Shared fixtures: small synthetic cars and maps written to a temporary folder."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"

# a `ridecalc serve` the developer left running must not serve the suite's subprocesses
# (tests/test_server.py starts its own and lifts this for its clients)
os.environ["RIDECALC_NO_SERVER"] = "1"


def write_grid(path: Path, frh, rrh, values) -> Path:
    lines = ["frh_mm\\rrh_mm," + ",".join(f"{r:g}" for r in rrh)]
    for i, f in enumerate(frh):
        lines.append(f"{f:g}," + ",".join("" if np.isnan(v) else f"{v:.12g}" for v in values[i]))
    path.write_text("\n".join(lines) + "\n")
    return path


SIMPLE_CAR = """\
name: simple
mass: {{total_kg: 600, front_axle_share: 0.45, unsprung_front_kg: 15, unsprung_rear_kg: 20,
       cg_height_m: 0.3, sprung_pitch_inertia_kg_m2: 800}}
wheelbase_m: 3.0
aero:
  czs: {{file: czs.csv, values: absolute}}
  cds: {{file: cds.csv, values: absolute}}
  balance: {{file: bal.csv, values: absolute}}
  fit: {fit}
suspension:
  front: {{spring_n_per_mm: {kf}, motion_ratio: {mrf}, gas_preload_n: {pf}{bumpf}}}
  rear: {{spring_n_per_mm: {kr}, motion_ratio: {mrr}, gas_preload_n: {pr}}}
tyres:
  front: {{t: [0, {t2}, 0, {ktf}, 0, 0, {t7}, 0]}}
  rear: {{t: [0, {t2}, 0, {ktr}, 0, 0, {t7}, 0]}}
static_ride_height_mm: {{front: 20, rear: 40}}
"""


@pytest.fixture
def simple_car(tmp_path):
    """A car with linear springs, Eq. 15 tyres and constant aero (CzS 1.5, CdS 1, 40 % front)."""

    def make(czs=1.5, cds=1.0, bal=0.40, fit="polynomial", kf=100.0, kr=80.0, mrf=1.0, mrr=1.0, pf=0.0, pr=0.0,
             ktf=250.0, ktr=260.0, t2=0.0, t7=0.0, bumpf="", extra=""):
        frh = np.arange(0, 41, 5.0)
        rrh = np.arange(0, 81, 10.0)
        ones = np.ones((frh.size, rrh.size))
        write_grid(tmp_path / "czs.csv", frh, rrh, czs * ones)
        write_grid(tmp_path / "cds.csv", frh, rrh, cds * ones)
        write_grid(tmp_path / "bal.csv", frh, rrh, bal * ones)
        text = SIMPLE_CAR.format(fit=fit, kf=kf, kr=kr, mrf=mrf, mrr=mrr, pf=pf, pr=pr, ktf=ktf, ktr=ktr, t2=t2,
                                 t7=t7, bumpf=bumpf) + textwrap.dedent(extra)
        path = tmp_path / "simple.yaml"
        path.write_text(text)
        return path

    return make


def pytest_addoption(parser):
    parser.addoption("--regen-golden", action="store_true", default=False,
                     help="rewrite tests/golden/*.csv from the current code instead of comparing")


@pytest.fixture
def regen_golden(request) -> bool:
    return request.config.getoption("--regen-golden")
