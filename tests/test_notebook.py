"""The tutorial notebook runs as written, top to bottom, in a fresh kernel (and is kept in git
without outputs)."""

from __future__ import annotations

import json

import pytest
from conftest import ROOT

NOTEBOOK = ROOT / "examples" / "tutorial.ipynb"


def test_the_notebook_is_kept_without_outputs():
    nb = json.loads(NOTEBOOK.read_text())
    assert all(not c.get("outputs") and c.get("execution_count") is None for c in nb["cells"] if c["cell_type"] == "code")


def test_the_tutorial_runs(tmp_path):
    nbformat = pytest.importorskip("nbformat", reason="the notebook test needs the test extra (nbclient)")
    nbclient = pytest.importorskip("nbclient", reason="the notebook test needs the test extra (nbclient)")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    # run where the notebook is (it finds configs/ beside it), in a temporary folder
    work = tmp_path / "examples"
    work.mkdir()
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    (tmp_path / "aero_maps").symlink_to(ROOT / "aero_maps")
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(work)}})
    client.execute()
    outputs = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not any(o.get("output_type") == "error" for o in c.outputs) for c in outputs)
    last = outputs[-1].outputs[-1]["data"]["text/plain"]
    assert "aero.correlation.czs_scale" in last and "'frh'" in last   # the calibration's values and RMS
    # the user's own plot is drawn inline, and nothing is written beside the notebook
    assert any("image/png" in o.get("data", {}) for c in outputs for o in c.outputs)
    assert list(work.iterdir()) == []
