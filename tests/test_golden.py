"""Golden outputs of the bundled setups: any change of a number beyond round-off shows here.

After an intended change of the model, regenerate with ``python -m pytest tests/test_golden.py
--regen-golden`` and review the diff of tests/golden/.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.cli import app

GOLDEN = Path(__file__).parent / "golden"
CASES = {
    "solve_setup1.csv": ["solve", str(CONFIGS / "setup1_baseline.yaml"), "-f", "csv"],
    "solve_setup2.csv": ["solve", str(CONFIGS / "setup2_porpoising.yaml"), "-f", "csv"],
    "stability_setup2.csv": ["stability", str(CONFIGS / "setup2_porpoising.yaml"), "-f", "csv"],
    "solve_quarter_dynamic.csv": ["solve", str(CONFIGS / "quarter_dynamic.yaml"), "-f", "csv"],
}


def _table(text: str):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden(name, regen_golden):
    r = CliRunner().invoke(app, CASES[name])
    assert r.exit_code == 0, r.stderr
    path = GOLDEN / name
    if regen_golden:
        GOLDEN.mkdir(exist_ok=True)
        path.write_text(r.stdout)
    head, rows = _table(r.stdout)
    ghead, grows = _table(path.read_text())
    assert head == ghead and len(rows) == len(grows)
    for row, grow in zip(rows, grows):
        for col, a, b in zip(head, row, grow):
            try:
                fa, fb = float(a), float(b)
            except ValueError:
                assert a == b, (name, col, a, b)
                continue
            assert fa == pytest.approx(fb, rel=1e-6, abs=1e-6) or (np.isnan(fa) and np.isnan(fb)), (name, col, a, b)
