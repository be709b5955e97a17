"""The bundled car, setups and maps (and a CI recipe), copied out for a user who has only the wheel.

In a wheel they sit in the package as ``ridecalc/examples`` (put there by the build from the
repository's ``configs/``, ``aero_maps/`` and ``examples/``); in a clone or an editable install they
are read from the repository itself, so there is one source for both.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from ridecalc.errors import InputError

PACKAGE_DIR = Path(__file__).resolve().parent


def source() -> dict[str, Path]:
    """Folder name in the copy -> where it comes from."""
    shipped = PACKAGE_DIR / "examples"
    if (shipped / "configs").is_dir():
        return {p.name: p for p in sorted(shipped.iterdir()) if (p.is_dir() or p.suffix == ".ipynb")
                and p.name != "__pycache__"}
    repo = PACKAGE_DIR.parent
    found = {name: repo / name for name in ("configs", "aero_maps") if (repo / name).is_dir()}
    if (repo / "examples").is_dir():  # its folders (ci/) and notebooks, beside configs/ in the copy
        found.update({p.name: p for p in sorted((repo / "examples").iterdir()) if p.is_dir() or p.suffix == ".ipynb"})
    if "configs" not in found:
        raise InputError("this installation carries no examples (reinstall ridecalc from its wheel or sdist)")
    return found


def copy(dest: str | Path, force: bool = False) -> list[Path]:
    """Copy the examples into ``dest``; refuse to overwrite a file unless ``force``."""
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise InputError(f"{dest}: exists and is not a folder")
    plan = []
    for name, src in source().items():
        if src.is_file():  # a notebook
            plan.append((src, dest / name))
            continue
        for f in sorted(src.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts:
                plan.append((f, dest / name / f.relative_to(src)))
    clash = [t for _, t in plan if t.exists()]
    if clash and not force:
        raise InputError(f"{dest}: {len(clash)} file(s) would be overwritten (e.g. {clash[0]}); "
                         "use --force to overwrite them")
    try:
        for f, t in plan:
            t.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(f, t)
    except OSError as exc:
        raise InputError(f"{dest}: cannot copy the examples there ({exc.strerror or exc})") from None
    return [t for _, t in plan]
