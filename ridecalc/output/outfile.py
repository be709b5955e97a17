"""Output files: checked before any work, written whole or not at all, never over an input.

Every result file and picture is written to a temporary file beside its target and renamed over it,
so a kill or a full disk leaves either the old file or the new one, never half of one. The new
file gets the mode the user's umask gives (0644 under the usual 0022), or keeps the mode of the
file it replaces.

What the target is decides how it is written:

- a symbolic link (of this user's) is written *through*: the temporary file goes beside the link's
  real target and is renamed there, so the link stays a link;
- a FIFO, a character device, or a descriptor by name (``/dev/stdout``, ``/dev/fd/N``,
  ``/proc/self/fd/N``) is written to directly, as a stream: it cannot be replaced, only fed; a block
  device or a socket is refused;
- a link is followed only where the kernel's ``protected_symlinks`` would follow it: another user's
  link in a sticky, world-writable folder (``/tmp``) is refused, so nobody can choose which file an
  output replaces;
- a file this process read as an input (the setup, a car file of its chain, a map, a track, a log:
  compared by device and inode, links resolved) is refused, before any work where the command knows
  its inputs up front and again at the moment of writing.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from ridecalc.errors import InputError, raise_if_interrupted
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


# a descriptor of this process by name: written to as it is (a redirected stdout may be a file)
_DESCRIPTOR = re.compile(r"/(dev/(stdout|stderr|fd/\d+)|proc/(self|thread-self|\d+)(/task/\d+)?/fd/\d+)")


def _trusted_link(link: str, st: os.stat_result) -> bool:
    """Whether a link may be followed (the kernel's ``protected_symlinks`` rule, whatever the
    machine's setting): not in a sticky, world-writable folder such as /tmp, or owned by this user or
    by the folder's owner. Another user's link there would choose which of this user's files an
    output replaces."""
    try:
        parent = os.stat(os.path.dirname(link) or ".")
    except OSError:
        return False
    shared = parent.st_mode & stat.S_ISVTX and parent.st_mode & stat.S_IWOTH
    return not shared or st.st_uid in (os.geteuid(), parent.st_uid)


def resolve(path: str | Path) -> tuple[Path, bool]:
    """Where an output to ``path`` goes, and whether it is fed as a stream (a pipe, a terminal, a
    descriptor) rather than replaced. Links are followed one by one, each checked (see
    :func:`_trusted_link`); a block device, a socket or a link of another user's is refused."""
    text = os.path.normpath(os.path.abspath(str(path)))
    if _DESCRIPTOR.fullmatch(text):
        return Path(text), True
    here = text
    for _ in range(40):
        st = _stat(here, follow=False)
        if st is None or not stat.S_ISLNK(st.st_mode):
            break
        if not _trusted_link(here, st):
            raise InputError(f"{path}: is a symbolic link of another user's (uid {st.st_uid}) in a shared folder; "
                             "ridecalc does not write through it (name another file)")
        here = os.path.normpath(os.path.join(os.path.dirname(here), os.readlink(here)))
    else:
        raise InputError(f"{path}: too many levels of symbolic links")
    st = _stat(here)
    if st is None or stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode):
        return Path(here), False
    if stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode):
        return Path(here), True
    raise InputError(f"{path}: is {'a block device' if stat.S_ISBLK(st.st_mode) else 'a socket'}; an output is a "
                     "file, a pipe or a terminal")


def streamed(path: str | Path) -> bool:
    """Whether ``path`` is written to directly rather than replaced (see the module)."""
    return resolve(path)[1]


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
        raise InputError(f"{path}: is a folder; expected a file name for {what}")
    refuse_inputs([path])
    real, stream = resolve(path)
    if stream:
        if not os.access(real, os.W_OK):
            raise InputError(f"{path}: cannot be written (permission denied)")
        return path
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
    real, stream = resolve(path)  # again: what is there now is what is written
    if stream:  # a pipe, a terminal, a descriptor: fed directly, never replaced
        try:
            yield str(real)
        except OSError as exc:
            raise InputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
        return
    path = real  # a link is written through to its target (check_target refused it if it is an input)
    folder = path.parent
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"{path}: cannot be written ({exc.strerror})") from None
    os.close(fd)
    try:
        yield tmp
        raise_if_interrupted()  # a Ctrl-C a library swallowed: nothing is written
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
