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


def test_install_hints_work_where_ridecalc_is(monkeypatch):
    """A clone says the editable form with its own path; a wheel install the extra's packages (no
    index has ridecalc, so "ridecalc[plot]" would not resolve)."""
    from ridecalc import install

    assert install.from_a_clone() and install.hint("plot") == f'pip install -e "{install.REPO}[plot]"'
    monkeypatch.setattr(install, "from_a_clone", lambda: False)
    assert install.hint("plot").startswith('pip install "matplotlib')
    assert "dask[distributed]" in install.hint("cluster") and "ridecalc[" not in install.hint("cluster")


def test_set_values_is_the_one_way_to_change_a_setup_in_code():
    import ridecalc
    from ridecalc.errors import InputError

    s = ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml")
    t = ridecalc.set_values(s, {"suspension.rear.spring_n_per_mm": 600, "static_ride_height_mm.rear": 38.5})
    assert t.suspension.rear.spring_n_per_mm == 600 and t.static_ride_height_mm.rear == 38.5
    assert s.suspension.rear.spring_n_per_mm == 500          # the original is untouched
    assert t.name == s.name and ridecalc.solve(t, speeds_kph=[250]).rrh_mm[0] > ridecalc.solve(
        s, speeds_kph=[250]).rrh_mm[0]                        # stiffer and higher: the rear sits higher
    for bad, said in (({"suspension.rear.sprng": 1}, "no such key"), ({"name": 3}, "not a number"),
                      ({"suspension.rear.spring_n_per_mm": "stiff"}, "expected a number"),
                      ({"suspension.rear.spring_n_per_mm": -5}, "suspension.rear.spring_n_per_mm"), ({}, "mapping")):
        with pytest.raises(InputError, match=said):
            ridecalc.set_values(s, bad)
    assert "set_values" in ridecalc.__all__ and "set_values" in dir(ridecalc)


def test_columns_are_typed_and_readable_by_a_python_name():
    import ridecalc

    s = ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml")
    r = ridecalc.sweep(s, vary={"suspension.rear.spring_n_per_mm": [400, 500]}, time_domain=False)
    spring = r["suspension.rear.spring_n_per_mm"]
    assert spring.dtype == float and list(spring) == [400.0, 500.0]
    np.testing.assert_array_equal(r.suspension__rear__spring_n_per_mm, spring)
    assert "suspension__rear__spring_n_per_mm" in dir(r)
    df = r.to_pandas()
    # without the time domain its columns are missing numbers: float NaN, not objects holding None
    td = [c for c in r.columns if c.startswith("td_")]
    assert td and all(df[c].dtype == float for c in td) and df[td[0]].isna().all()
    assert np.isnan(getattr(r, td[0])).all()
    # summaries hold plain Python numbers and strings
    lap = ridecalc.lap(s, time_domain=False)

    def plain(x):
        if isinstance(x, dict):
            return all(plain(v) for v in x.values())
        if isinstance(x, list):
            return all(plain(v) for v in x)
        return x is None or type(x) in (int, float, str, bool)

    assert plain(lap.summary) and plain(r.summary)


def test_truth_columns_are_bool():
    import ridecalc

    r = ridecalc.solve(ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml"), speeds_kph=[0, 250])
    assert r["plank_contact"].dtype == bool and r.to_pandas()["converged"].dtype == bool
