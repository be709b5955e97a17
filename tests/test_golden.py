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
    # the time-domain verdicts of the bundled cases (5 roads each where there is roughness)
    "simulate_setup1.csv": ["simulate", str(CONFIGS / "setup1_baseline.yaml"), "-f", "csv"],
    "simulate_setup2.csv": ["simulate", str(CONFIGS / "setup2_porpoising.yaml"), "-f", "csv"],
    "simulate_quarter_dynamic.csv": ["simulate", str(CONFIGS / "quarter_dynamic.yaml"), "-f", "csv"],
    "simulate_quarter_bump.csv": ["simulate", str(CONFIGS / "quarter_damping_up_bump.yaml"), "-f", "csv"],
    "simulate_quarter_stall_kerb.csv": ["simulate", str(CONFIGS / "quarter_stall_kerb.yaml"), "-f", "csv"],
}


def _table(text: str):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def _differences(new: str, old: str) -> list[str]:
    """Cells of ``new`` that differ from ``old`` beyond round-off (rel and abs 1e-6)."""
    head, rows = _table(new)
    ghead, grows = _table(old)
    if head != ghead or len(rows) != len(grows):
        return [f"columns or rows differ: {head} ({len(rows)} rows) vs {ghead} ({len(grows)} rows)"]
    out = []
    for i, (row, grow) in enumerate(zip(rows, grows)):
        for col, a, b in zip(head, row, grow):
            try:
                fa, fb = float(a), float(b)
            except ValueError:
                if a != b:
                    out.append(f"row {i} {col}: {a!r} vs {b!r}")
                continue
            if not (fa == pytest.approx(fb, rel=1e-6, abs=1e-6) or (np.isnan(fa) and np.isnan(fb))):
                out.append(f"row {i} {col}: {a} vs {b}")
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden(name, regen_golden, capsys):
    r = CliRunner().invoke(app, CASES[name])
    assert r.exit_code == 0, r.stderr
    path = GOLDEN / name
    old = path.read_text() if path.exists() else None
    if regen_golden:
        # write the new file, and say what moved against the one it replaces (review the diff)
        GOLDEN.mkdir(exist_ok=True)
        path.write_text(r.stdout)
        moved = _differences(r.stdout, old) if old is not None else ["new golden file"]
        if moved:  # past pytest's capture: this is what the reviewer of the diff wants to see
            with capsys.disabled():
                print(f"\n{name}: regenerated, {len(moved)} cell(s) moved: {'; '.join(moved[:5])}")
        return
    assert old is not None, f"no golden file {path}: run with --regen-golden once and commit it"
    moved = _differences(r.stdout, old)
    assert not moved, f"{name}: {len(moved)} cell(s) moved: {'; '.join(moved[:10])}"
