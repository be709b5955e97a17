"""This installation: its version, and how to install an optional part, said as it works where
this ridecalc is installed."""

from __future__ import annotations

from pathlib import Path

VERSION = "0.9.0"  # ridecalc.__version__; the packaging reads it here (pyproject.toml)

REPO = Path(__file__).resolve().parent.parent
PACKAGES = {"plot": "matplotlib", "cluster": "dask[distributed]", "parquet": "pyarrow", "pandas": "pandas"}


def from_a_clone() -> bool:
    """Installed from a clone of the repository (an editable install), not from a wheel."""
    return (REPO / "pyproject.toml").is_file() and (REPO / "ridecalc" / "__init__.py").is_file()


def hint(extra: str) -> str:
    """``pip install -e "/path/to/clone[plot]"`` in a clone; from a wheel, the extra's own packages
    (no index has ridecalc: ``ridecalc[plot]`` would not resolve)."""
    if from_a_clone():
        return f'pip install -e "{REPO}[{extra}]"'
    try:
        from importlib.metadata import requires

        marker = f'extra == "{extra}"'
        reqs = [r.split(";")[0].strip() for r in requires("ridecalc") or [] if marker in r.replace("'", '"')]
    except Exception:  # no metadata (a bare checkout on sys.path): the package we know
        reqs = []
    return "pip install " + " ".join(f'"{r}"' for r in (reqs or [PACKAGES.get(extra, extra)]))
