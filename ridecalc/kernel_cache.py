"""Where the compiled kernels are cached, keyed on the package's own source.

numba's ``cache=True`` keys a cached kernel on the file that defines it, not on the modules whose
globals it read at compile time: edit ``elements.py`` or a parameter layout and a warm cache would
run the old physics. So every kernel of one installed source lives in a folder named after the
version and a hash of all the package's ``.py`` files: any edit or upgrade compiles afresh.

The folder is under the user's cache folder (``$XDG_CACHE_HOME/ridecalc``, default
``~/.cache/ridecalc``), never in site-packages, so a read-only install works; ``RIDECALC_CACHE_DIR``
moves it. This module must be imported before any module that defines a kernel (the package's
``__init__`` does that); it imports nothing numeric.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def source_hash() -> str:
    """A short hash of every ``.py`` file of the package (names and contents)."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        h.update(str(path.relative_to(PACKAGE_DIR)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """The folder holding every ridecalc kernel cache of this user."""
    if os.environ.get("RIDECALC_CACHE_DIR"):
        return Path(os.environ["RIDECALC_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ridecalc"


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-", delete=True)
        probe.close()
        return True
    except OSError:
        return False


def kernel_dir(version: str) -> Path:
    """This source's cache folder (created); a temporary one when the user's cannot be written."""
    name = f"{version}-{source_hash()}"
    folder = cache_root() / name
    if not _writable(folder):
        folder = Path(tempfile.gettempdir()) / f"ridecalc-{os.getuid() if hasattr(os, 'getuid') else 0}" / name
        folder.mkdir(parents=True, exist_ok=True)
    return folder


def is_cold(folder: Path) -> bool:
    """True when nothing has been compiled into ``folder`` yet."""
    return not any(folder.rglob("*.nbi"))


def clear() -> tuple[Path, int]:
    """Remove every cached kernel of this user; return the folder and how many files went."""
    root = cache_root()
    n = sum(1 for p in root.rglob("*") if p.is_file()) if root.exists() else 0
    shutil.rmtree(root, ignore_errors=True)
    return root, n


def install(version: str) -> Path:
    """Point numba's cache at this source's folder (before any kernel is defined)."""
    folder = kernel_dir(version)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    numba = sys.modules.get("numba")
    if numba is not None:  # numba imported before ridecalc (a notebook): set its live config too
        numba.config.CACHE_DIR = str(folder)
    return folder
