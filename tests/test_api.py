"""The Python API: the README's example runs as written, and results agree with the command line."""

from __future__ import annotations

import csv
import io
import re

import numpy as np
import pytest
from conftest import CONFIGS, ROOT

import ridecalc
from ridecalc import cli
from ridecalc.errors import InputError


def test_readme_example_runs_and_prints_what_it_says(capsys, monkeypatch):
    text = (ROOT / "README.md").read_text()
    code = re.search(r"## Python API.*?```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(ROOT)
    exec(compile(code, "README example", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    claimed = [line.split("# ", 1)[1].strip() for line in code.splitlines() if "print(" in line and "# " in line]
    assert [" ".join(p.split()) for p in printed] == [" ".join(c.split()) for c in claimed]


def test_api_matches_the_command_line(capsys):
    setup = CONFIGS / "setup1_baseline.yaml"
    r = ridecalc.solve(setup, speeds_kph=[0, 100, 250])
    assert cli.main(["solve", str(setup), "--speeds", "0,100,250", "-f", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    np.testing.assert_allclose(r.rrh_mm, [float(x["rrh_mm"]) for x in rows], rtol=1e-12)
    assert r.to_rows()[2]["speed_kph"] == 250.0 and "frh_mm" in dir(r)
    with pytest.raises(AttributeError, match="columns"):
        r.no_such_column


def test_api_errors_are_the_input_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n")
    with pytest.raises(InputError) as info:
        ridecalc.load_setup(bad)
    assert isinstance(info.value, ValueError) and str(bad) in "\n".join(info.value.problems)


def test_api_plot_and_compare(tmp_path):
    pytest.importorskip("matplotlib")
    st = ridecalc.stability(CONFIGS / "setup2_porpoising.yaml", speeds_kph=np.arange(150, 291, 10.0))
    assert st.plot(tmp_path / "m.png").stat().st_size > 1000
    cmp = ridecalc.compare(CONFIGS / "setup1_baseline.yaml", CONFIGS / "setup3_raised_5_10.yaml", time_domain=False)
    figures = dict(zip(cmp.figure, cmp.delta))
    assert figures["downforce_250kph_n"] < 0  # raising the car costs downforce
