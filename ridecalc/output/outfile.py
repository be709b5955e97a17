"""Output files: checked before any work, written whole or not at all, never over an input.

Every result file and picture is written to a temporary file beside its target and renamed over it,
so a kill or a full disk leaves either the old file or the new one, never half of one. The new
file gets the mode the user's umask gives (0644 under the usual 0022), or keeps the mode of the
file it replaces.

What the target is decides how it is written:

- a symbolic link is written *through*: the temporary file goes beside the link's real target and
  is renamed there, so the link stays a link;
- a FIFO, a character device, a socket, or anything under ``/dev`` or ``/proc`` (``/dev/stdout``)
  is written to directly, as a stream: it cannot be replaced, only fed;
- a file this process read as an input (the setup, a car file of its chain, a map, a track, a log:
  compared by device and inode, links resolved) is refused, before any work where the command knows
  its inputs up front and again at the moment of writing.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from ridecalc.errors import InputError
from ridecalc.input import safefile


def _stat(path: str | Path, follow: bool = True) -> os.stat_result | None:
    """``os.stat`` of ``path``, None when nothing is there; an over-long name is the user's error."""
    try:
        return os.stat(path, follow_symlinks=follow)
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise InputError(f"{str(path)[:60]}...: the file name is too long ({len(os.fsencode(str(path)))} "
                             "bytes; a name may have at most 255 bytes and a path 4096)") from None
        if exc.errno == errno.ELOOP:
            raise InputError(f"{path}: {exc.strerror}") from None
        return None  # ENOTDIR, EACCES: the folder's checks say what is wrong


def streamed(path: str | Path) -> bool:
    """Whether ``path`` is written to directly rather than replaced (see the module)."""
    text = os.path.abspath(str(path))
    if text.startswith(("/dev/", "/proc/")):
        return True
    st = _stat(path)
    return st is not None and not stat.S_ISREG(st.st_mode) and not stat.S_ISDIR(st.st_mode)


def refuse_inputs(targets: Iterable[str | Path | None], inputs: Iterable[str | Path] = ()) -> None:
    """Refuse any target that is one of ``inputs`` or a file this process has read (same device and
    inode, links resolved): no output of a command may replace what it reads."""
    known = [st for st in (_stat(p) for p in inputs) if st is not None and stat.S_ISREG(st.st_mode)]
    for target in targets:
        if target is None:
            continue
        st = _stat(target)
        if st is None or not stat.S_ISREG(st.st_mode):
            continue
        if safefile.was_read(st) or any(os.path.samestat(st, k) for k in known):
            raise InputError(f"{target}: is an input of this command (the setup, a file of its car: chain, a map, "
                             "a track or a log); name another file for the output")


def check_target(path: str | Path, suffixes: tuple[str, ...] | None = None, what: str = "output") -> Path:
    """Refuse, before any work, an output path that cannot be written (or has the wrong ending)."""
    path = Path(path)
    if suffixes is not None and path.suffix.lower() not in suffixes:
        kinds = ", ".join(suffixes[:-1]) + f" or {suffixes[-1]}" if len(suffixes) > 1 else suffixes[0]
        raise InputError(f"{path}: {what} is written as {kinds} (found {path.suffix or 'no extension'})")
    st = _stat(path)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise InputError(f"{path}: is a folder; expected a file name for the {what}")
    refuse_inputs([path])
    if streamed(path):
        if st is None:
            raise InputError(f"{path}: does not exist (a device or a pipe is written to, never created)")
        if not os.access(path, os.W_OK):
            raise InputError(f"{path}: cannot be written (permission denied)")
        return path
    real = Path(os.path.realpath(path))
    folder = real.parent
    if not folder.is_dir():
        raise InputError(f"{path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{path}: the folder {folder} cannot be written (permission denied)")
    if st is not None and not os.access(real, os.W_OK):
        raise InputError(f"{path}: the file exists and cannot be overwritten (permission denied)")
    if len(os.fsencode(real.name)) > 240:  # room for the temporary file's prefix and suffix
        raise InputError(f"{str(path)[:60]}...: the file name is too long ({len(os.fsencode(real.name))} bytes; "
                         "at most 240 here)")
    return path


def _mode_for(path: Path) -> int:
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic(path: str | Path) -> Iterator[str]:
    """A temporary file name beside ``path``; renamed over ``path`` when the block succeeds."""
    path = check_target(path)
    if streamed(path):  # a pipe or a device: fed directly, never replaced
        try:
            yield str(path)
        except OSError as exc:
            raise InputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
        return
    path = Path(os.path.realpath(path))  # a link is written through to its target
    folder = path.parent
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"{path}: cannot be written ({exc.strerror})") from None
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise InputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all."""
    with atomic(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
