"""Output files: checked before any work, written whole or not at all, never over an input.

Every result file and picture is written to a temporary file in a private folder (this user's alone,
mode 0700) made beside its target, and renamed over the target, so a kill or a full disk leaves
either the old file or the new one, never half of one, and nobody else can swap the temporary file
for a link while it is written. The new file gets the mode the user's umask gives (0644 under the
usual 0022), or keeps the mode of the file it replaces.

What the target is decides how it is written:

- a symbolic link is written *through*: the file goes beside the link's real target and is renamed
  there, so the link stays a link; but only when nobody else can choose where it points: the link,
  each link of a chain, and every folder on its way (the link's folder and the folders above it) are
  this user's or root's, and none of those folders is writable by every user without being sticky.
  Another user's link, or a link in another user's folder (``/tmp/theirs/out.csv`` pointing at
  ``~/.ssh/authorized_keys``), is refused, naming the link and its owner;
- a FIFO, a character device, or a descriptor by name (``/dev/stdout``, ``/dev/fd/N``,
  ``/proc/self/fd/N``) is written to directly, as a stream: it cannot be replaced, only fed. A FIFO
  is opened without blocking: when no reader comes within :data:`FIFO_WAIT_S` seconds the output is
  refused ("nobody reads it") instead of waiting forever; a block device or a socket is refused;
- a file this process read as an input (the setup, a car file of its chain, a map, a track, a log:
  compared by device and inode, links resolved) is refused, before any work where the command knows
  its inputs up front and again at the moment of writing.

The path is walked by :func:`ridecalc.privatedir.walk`: one name at a time from ``/``, each folder
opened (without following a link) and held, each link judged from the folders held at that moment;
the file is then written through those descriptors, never through a path looked up again.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import shutil
import stat
import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from ridecalc.errors import InputError, raise_if_interrupted
from ridecalc.input import safefile
from ridecalc.privatedir import DIR_FLAGS, Walk, too_long, walk

FIFO_WAIT_S = 5.0  # how long an output FIFO may wait for its reader [s]

_PROC_FD = os.path.isdir("/proc/self/fd")


def _stat(path: str | Path, follow: bool = True) -> os.stat_result | None:
    """``os.stat`` of ``path``, None when nothing is there; an over-long name is the user's error."""
    try:
        return os.stat(path, follow_symlinks=follow)
    except FileNotFoundError:
        return None
    except (ValueError, UnicodeError):
        return None  # a NUL byte or a lone surrogate: the walk names it
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise too_long(path) from None
        if exc.errno == errno.ELOOP:
            raise InputError(f"{path}: {exc.strerror}") from None
        return None  # ENOTDIR, EACCES: the folder's checks say what is wrong


# a descriptor of this process by name: written to as it is (a redirected stdout may be a file)
_DESCRIPTOR = re.compile(r"/(dev/(stdout|stderr|fd/\d+)|proc/(self|thread-self|\d+)(/task/\d+)?/fd/\d+)")


def _in(fd: int, name: str, folder: str) -> str:
    """The path of ``name`` inside the folder open as ``fd`` (``folder`` where /proc is missing): every
    use goes through the checked descriptor, never through a path looked up again."""
    return f"/proc/self/fd/{fd}/{name}" if _PROC_FD else os.path.join(folder, name)


def _kind(st: os.stat_result) -> str:
    return "a block device" if stat.S_ISBLK(st.st_mode) else "a socket"


def resolve(path: str | Path) -> tuple[Path, bool]:
    """Where an output to ``path`` goes, and whether it is fed as a stream (a pipe, a terminal, a
    descriptor) rather than replaced. Links are followed one by one, each judged (see the module); a
    block device, a socket or a link someone else could choose is refused."""
    text = os.path.normpath(os.path.abspath(str(path)))
    if _DESCRIPTOR.fullmatch(text):
        return Path(text), True
    with walk(path) as place:
        return place.path, _streamed(place, path)


def _streamed(place: Walk, path) -> bool:
    st = place.st
    if place.rest or st is None or stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode):
        return False
    if stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode):
        return True
    raise InputError(f"{path}: is {_kind(st)}; an output is a file, a pipe or a terminal")


def streamed(path: str | Path) -> bool:
    """Whether ``path`` is written to directly rather than replaced (see the module)."""
    return resolve(path)[1]


def _refuse_input(target, st: os.stat_result | None, known: Iterable[os.stat_result] = ()) -> None:
    if st is not None and stat.S_ISREG(st.st_mode) and (
            safefile.was_read(st) or any(os.path.samestat(st, k) for k in known)):
        raise InputError(f"{target}: is an input of this command (the setup, a file of its car: chain, a map, "
                         "a track or a log); name another file for the output")


def refuse_inputs(targets: Iterable[str | Path | None], inputs: Iterable[str | Path] = ()) -> None:
    """Refuse any target that is one of ``inputs`` or a file this process has read (same device and
    inode, links resolved): no output of a command may replace what it reads."""
    known = [st for st in (_stat(p) for p in inputs) if st is not None and stat.S_ISREG(st.st_mode)]
    for target in targets:
        if target is not None:
            _refuse_input(target, _stat(target), known)


def _check_place(place: Walk, path: Path, what: str) -> bool:
    """Refuse what the walk found if it cannot be written; whether it is a stream."""
    if place.rest:
        raise InputError(f"{path}: the folder {Path(place.folder(), *place.rest[:-1])} does not exist")
    st = place.st
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise InputError(f"{path}: is a folder; expected a file name for {what}")
    _refuse_input(path, st)
    if _streamed(place, path):
        if not os.access(place.name, os.W_OK, dir_fd=place.fd):
            raise InputError(f"{path}: cannot be written (permission denied)")
        return True
    if not os.access(".", os.W_OK | os.X_OK, dir_fd=place.fd):
        raise InputError(f"{path}: the folder {place.folder()} cannot be written (permission denied)")
    if st is not None and not os.access(place.name, os.W_OK, dir_fd=place.fd):
        raise InputError(f"{path}: the file exists and cannot be overwritten (permission denied)")
    if len(os.fsencode(place.name)) > 240:  # room for the private folder's prefix and suffix
        raise InputError(f"{str(path)[:60]}...: the file name is too long ({len(os.fsencode(place.name))} bytes; "
                         "at most 240 here)")
    return False


def check_target(path: str | Path, suffixes: tuple[str, ...] | None = None, what: str = "output") -> Path:
    """Refuse, before any work, an output path that cannot be written (or has the wrong ending)."""
    path = Path(path)
    if suffixes is not None and path.suffix.lower() not in suffixes and not _DESCRIPTOR.fullmatch(
            os.path.normpath(os.path.abspath(str(path)))):  # a stream (-o -, /dev/stdout) has no extension to check
        kinds = ", ".join(suffixes[:-1]) + f" or {suffixes[-1]}" if len(suffixes) > 1 else suffixes[0]
        raise InputError(f"{path}: {what} is written as {kinds} (found {path.suffix or 'no extension'})")
    if _DESCRIPTOR.fullmatch(os.path.normpath(os.path.abspath(str(path)))):
        if not os.access(path, os.W_OK):
            raise InputError(f"{path}: cannot be written (permission denied)")
        return path
    with walk(path) as place:
        _check_place(place, path, what)
    return path


def _umask_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _open_stream(name: str, dir_fd: int | None, path, *, fifo: bool) -> int:
    """The FIFO or device ``name`` opened for writing without blocking: a FIFO nobody reads is
    waited for at most FIFO_WAIT_S, then refused."""
    deadline = time.monotonic() + FIFO_WAIT_S
    while True:
        try:
            fd = os.open(name, os.O_WRONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC |
                         (os.O_NOFOLLOW if dir_fd is not None else 0), dir_fd=dir_fd)
        except OSError as exc:
            if exc.errno != errno.ENXIO or not fifo:
                raise InputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
            if time.monotonic() >= deadline:
                raise InputError(f"{path}: is a pipe (FIFO) that nobody reads (no reader came within "
                                 f"{FIFO_WAIT_S:g} s); start its reader first, or name a file") from None
            raise_if_interrupted()
            time.sleep(0.05)
            continue
        st = os.fstat(fd)
        if stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode) or dir_fd is None:
            return fd
        os.close(fd)
        raise InputError(f"{path}: changed while it was opened; name it again")


@contextlib.contextmanager
def _stream(place: Walk, path: Path) -> Iterator[str]:
    """A name that reaches the FIFO or device ``place`` holds, open (a reader is there) while the
    block writes. In a folder someone else may change, the name is a link of this user's, in a
    private folder, to the open descriptor: nobody can swap the FIFO for a link meanwhile."""
    fd = _open_stream(place.name, place.fd, path, fifo=stat.S_ISFIFO(place.st.st_mode))
    private = None
    try:
        if place.foreign() is None or not _PROC_FD:
            yield _in(place.fd, place.name, place.folder())
            return
        private = tempfile.mkdtemp(prefix="ridecalc-out-")
        name = os.path.join(private, place.name)
        os.symlink(f"/proc/self/fd/{fd}", name)
        yield name
    except OSError as exc:
        raise InputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
        if private is not None:
            shutil.rmtree(private, ignore_errors=True)


def _private_folder(place: Walk) -> tuple[str, int]:
    """A new folder beside the target, this user's alone (0700), and its descriptor."""
    for _ in range(100):
        name = f".{place.name[:200]}.{secrets.token_hex(4)}"
        try:
            os.mkdir(name, 0o700, dir_fd=place.fd)
        except FileExistsError:
            continue
        fd = os.open(name, DIR_FLAGS | os.O_NOFOLLOW, dir_fd=place.fd)
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode) and st.st_uid == os.geteuid() and not st.st_mode & 0o077:
            return name, fd
        os.close(fd)
        raise OSError(errno.EPERM, "its temporary folder was replaced while it was made")
    raise OSError(errno.EEXIST, "no free temporary name")


@contextlib.contextmanager
def _replace(place: Walk, path: Path) -> Iterator[str]:
    """A temporary file name in a private folder beside the target; renamed over the target (by the
    folder's descriptor) when the block succeeds."""
    shown = place.path
    try:
        sub, sub_fd = _private_folder(place)
    except OSError as exc:
        raise InputError(f"{shown}: cannot be written ({exc.strerror})") from None
    try:
        os.close(os.open(place.name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600,
                         dir_fd=sub_fd))
        tmp = _in(sub_fd, place.name, os.path.join(place.folder(), sub))
        yield tmp
        raise_if_interrupted()  # a Ctrl-C a library swallowed: nothing is written
        now = place.lstat(place.name, path)  # what is there at the moment of writing
        _refuse_input(path, now)
        keep = now is not None and stat.S_ISREG(now.st_mode)
        os.chmod(tmp, stat.S_IMODE(now.st_mode) if keep else _umask_mode())
        os.replace(place.name, place.name, src_dir_fd=sub_fd, dst_dir_fd=place.fd)
    except OSError as exc:
        raise InputError(f"{shown}: cannot be written ({exc.strerror or exc})") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(place.name, dir_fd=sub_fd)
        with contextlib.suppress(OSError):
            if os.path.samestat(os.stat(sub, dir_fd=place.fd, follow_symlinks=False), os.fstat(sub_fd)):
                os.rmdir(sub, dir_fd=place.fd)
        os.close(sub_fd)


@contextlib.contextmanager
def atomic(path: str | Path) -> Iterator[str]:
    """A name to write the output to: a temporary file renamed over ``path`` when the block succeeds,
    or the pipe, terminal or descriptor ``path`` names (fed directly, never replaced). The path is
    checked again, on the descriptors the write goes through."""
    path = check_target(path)
    text = os.path.normpath(os.path.abspath(str(path)))
    if _DESCRIPTOR.fullmatch(text):
        fd = _open_stream(text, None, path, fifo=True) if stat.S_ISFIFO(getattr(_stat(text), "st_mode", 0)) else None
        try:
            yield text
        except OSError as exc:
            raise InputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
        finally:
            if fd is not None:
                os.close(fd)
        return
    with walk(path) as place:
        stream = _check_place(place, path, "output")
        with (_stream if stream else _replace)(place, path) as name:
            yield name


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all."""
    with atomic(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
