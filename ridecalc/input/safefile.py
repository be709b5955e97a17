"""Reading an input file: a regular file of bounded size, checked on the open descriptor.

A setup, a car, a map, a track or a log named by a user may be a link to anything: ``/dev/zero``
(read until memory runs out), a FIFO nobody writes to (the read blocks forever), a device. Each is
opened without blocking, then the *descriptor* is checked (a path checked first and opened later
could be swapped in between): a regular file, no larger than its cap. The device and inode of every
file read are kept, so that no output of this process can replace one (see ``output.outfile``).
"""

from __future__ import annotations

import contextlib
import io
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from ridecalc.errors import InputError

MAX_DATA_BYTES = 200 * 1024 * 1024   # a map, run list, track, log or road profile
MAX_YAML_BYTES = 10 * 1024 * 1024    # a setup or car file (ours are a few kB)

_READ: set[tuple[int, int]] = set()  # (st_dev, st_ino) of every file this process has read


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder")):
        if test(mode):
            return name
    return "not a regular file"


def problem(path: str | Path, cap: int | None = None) -> str | None:
    """Why ``path`` cannot be read as an input (None when it can, or when it does not exist: the
    reader says that in its own words). Opens without blocking and checks the descriptor."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except FileNotFoundError:
        return None
    except IsADirectoryError:
        return "is a folder, expected a file"
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    except (ValueError, UnicodeError):  # a NUL byte or a lone surrogate in the name
        return "is not a file name this system can open"
    try:
        return _descriptor_problem(os.fstat(fd), MAX_DATA_BYTES if cap is None else cap)
    finally:
        os.close(fd)


def _descriptor_problem(st: os.stat_result, cap: int) -> str | None:
    if not stat.S_ISREG(st.st_mode):
        return f"is {_kind(st.st_mode)}, expected a regular file"
    if st.st_size > cap:
        return f"is {st.st_size / 1e6:.0f} MB; an input file may hold at most {cap / 1e6:.0f} MB"
    return None


def _opened(path: str | Path, what: str, cap: int) -> tuple[int, os.stat_result]:
    """``path`` opened without blocking and checked on its descriptor (a regular file of at most
    ``cap`` bytes): the descriptor and its stat, or an InputError naming it and ``what`` it is."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except (ValueError, UnicodeError):  # a NUL byte or a lone surrogate in the name
        raise InputError(f"{path!r}: the {what}'s name is not one this system can open") from None
    try:
        st = os.fstat(fd)
        why = _descriptor_problem(st, cap)
        if why is not None:
            raise InputError(f"{path}: the {what} {why}")
    except BaseException:
        os.close(fd)
        raise
    return fd, st


def read_bytes(path: str | Path, what: str, cap: int | None = None) -> bytes:
    """The bytes of the regular file ``path`` (at most ``cap``), or an InputError naming it and ``what``
    it was read as (default cap: MAX_DATA_BYTES; FileNotFoundError and IsADirectoryError pass through for the caller's message)."""
    cap = MAX_DATA_BYTES if cap is None else cap
    fd, st = _opened(path, what, cap)
    try:
        chunks, size = [], 0
        while True:
            part = os.read(fd, 1 << 20)
            if not part:
                break
            size += len(part)
            if size > cap:  # it grew while being read
                raise InputError(f"{path}: the {what} holds more than {cap / 1e6:.0f} MB")
            chunks.append(part)
        _READ.add((st.st_dev, st.st_ino))
        return b"".join(chunks)
    finally:
        os.close(fd)


class _Capped(io.FileIO):
    """A file read as a stream that may not grow past its cap while it is read."""

    def __init__(self, fd: int, path: str | Path, what: str, cap: int):
        super().__init__(fd, "r", closefd=True)
        self._left, self._at, self._cap = cap, f"{path}: the {what}", cap

    def readinto(self, buffer) -> int | None:
        n = super().readinto(buffer)
        if n:
            self._left -= n
            if self._left < 0:
                raise InputError(f"{self._at} holds more than {self._cap / 1e6:.0f} MB")
        return n


@contextlib.contextmanager
def open_text(path: str | Path, what: str, cap: int | None = None, encoding: str = "utf-8-sig") -> Iterator[io.TextIOWrapper]:
    """The regular file ``path`` (at most ``cap``) open as text, to be read line by line without
    holding it whole (a 200 MB log would take gigabytes as one string and its lines): the checks
    of :func:`read_bytes` on the open descriptor, the same errors. Lines end as in the file
    (``newline=""``, as the csv module wants)."""
    cap = MAX_DATA_BYTES if cap is None else cap
    fd, st = _opened(path, what, cap)
    try:
        raw = _Capped(fd, path, what, cap)
    except BaseException:
        os.close(fd)
        raise
    _READ.add((st.st_dev, st.st_ino))
    with io.TextIOWrapper(io.BufferedReader(raw, 1 << 20), encoding=encoding, newline="") as text:
        yield text


def was_read(st: os.stat_result) -> bool:
    """Whether the file ``st`` describes is one this process read as an input."""
    return (st.st_dev, st.st_ino) in _READ
