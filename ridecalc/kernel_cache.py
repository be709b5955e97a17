"""Where the compiled kernels are cached, keyed on the package's own source.

numba's ``cache=True`` keys a cached kernel on the file that defines it, not on the modules whose
globals it read at compile time: edit ``elements.py`` or a parameter layout and a warm cache would
run the old physics. So every kernel of one installed source lives in a folder named after the
version and a hash of all the package's ``.py`` files: any edit or upgrade compiles afresh.

The folder is under the user's cache folder (``$XDG_CACHE_HOME/ridecalc``, default
``~/.cache/ridecalc``), never in site-packages, so a read-only install works; ``RIDECALC_CACHE_DIR``
(or a ``NUMBA_CACHE_DIR`` set by the user) moves it. This module must be imported before any module that defines a kernel (the package's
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


_INHERITED = "_RIDECALC_CACHE_ROOT"  # set by install(), so that child processes keep the same root


def cache_root() -> Path:
    """The folder holding every ridecalc kernel cache of this user: ``RIDECALC_CACHE_DIR``, else a
    ``NUMBA_CACHE_DIR`` the user set (ours go in folders inside it), else the user's cache folder."""
    for var in ("RIDECALC_CACHE_DIR", _INHERITED, "NUMBA_CACHE_DIR"):
        if os.environ.get(var):
            return Path(os.environ[var])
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
        folder = _private_temp() / name
        folder.mkdir(parents=True, exist_ok=True)
    return folder


def _private_temp() -> Path:
    """This user's private folder in the temporary folder (``ridecalc-<uid>``, checked without
    following a link: a kernel cache is code, and another user may have made that name first); a
    fresh private folder when that one is not this user's alone."""
    shared = Path(tempfile.gettempdir()) / f"ridecalc-{os.getuid() if hasattr(os, 'getuid') else 0}"
    if hasattr(os, "O_NOFOLLOW"):
        from ridecalc.privatedir import open_private

        try:
            os.close(open_private(shared, create=True))
            return shared
        except OSError:
            pass
    return Path(tempfile.mkdtemp(prefix="ridecalc-kernels-"))


def clear() -> tuple[Path, int]:
    """Remove every ridecalc kernel folder (``<version>-<hash>``) under the cache root; other
    things there (another program's numba cache) stay. Return the root and how many files went."""
    import re

    root = cache_root()
    n = 0
    if root.is_dir():
        for folder in root.iterdir():
            if folder.is_dir() and re.fullmatch(r"[0-9A-Za-z.+_-]+-[0-9a-f]{16}", folder.name):
                n += sum(1 for p in folder.rglob("*") if p.is_file())
                shutil.rmtree(folder, ignore_errors=True)
    return root, n


_FOLDER: list[Path] = []  # this source's folder, once installed


def remembered(key: str, compute):
    """``compute()`` (a JSON-able value: lists of floats round-trip exactly), kept in this source's
    folder under ``key`` so that a later process reads it instead (filter designs: the filter
    design library costs half a second to import). Without a folder, or on a damaged file, it is
    computed again."""
    import json

    if not _FOLDER:
        return compute()
    path = _FOLDER[0] / "designs.json"
    try:
        known = json.loads(path.read_text())
    except (OSError, ValueError):
        known = {}
    if key in known:
        return known[key]
    value = compute()
    known[key] = value
    try:  # whole or not at all: another process may be writing the same file
        tmp = tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=".designs-", suffix=".tmp", delete=False)
        with tmp:
            json.dump(known, tmp)
        os.replace(tmp.name, path)
    except OSError:
        pass
    return value


def install(version: str) -> Path:
    """Point numba's cache at this source's folder (before any kernel is defined)."""
    root = cache_root()
    folder = kernel_dir(version)
    _FOLDER[:] = [folder]
    os.environ[_INHERITED] = str(root)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    numba = sys.modules.get("numba")
    if numba is not None:  # numba imported before ridecalc (a notebook): set its live config too
        numba.config.CACHE_DIR = str(folder)
    return folder


def compile_aside() -> None:
    """Compile the time-domain kernels in a second process, and the lap's in a third, while this one
    compiles the rest (see ridecalc.analysis.precompile); they are stopped when this process ends.
    The lap's beside the others, not after them: a sweep laps its pick last, and the time-domain
    kernels take longer than the command takes to get there."""
    import atexit
    import subprocess

    procs = []
    for what in ("time_domain_kernels", "lap_kernels"):  # the lap's few seconds beside, not after, the rest
        try:
            procs.append(subprocess.Popen([sys.executable, "-c", f"from ridecalc.analysis import precompile; "
                                           f"precompile.{what}()"], stdin=subprocess.DEVNULL,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        except OSError:
            return  # the command compiles them itself
    atexit.register(lambda: [p.terminate() for p in procs if p.poll() is None])


def is_cold(folder: Path) -> bool:
    """No compiled kernel in ``folder`` yet: the next numerical command compiles them."""
    return not folder.is_dir() or next(folder.rglob("*.nbi"), None) is None
