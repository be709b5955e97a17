"""Folders and links another user may have prepared: opened and checked without following links.

A folder only this user can enter (:func:`open_private`): the server's socket and, where the
user's cache cannot be written, the compiled kernels live in a folder under a shared temporary
folder (``/tmp/ridecalc-<uid>``). Another user may have made that name first: as a folder of their
own (and put a fake server or a poisoned kernel in it), or as a link to a folder of this user's (so
that a socket lands in ``~/.ssh``). So the name is opened without following a link and the
*descriptor* is checked: a folder, this user's, mode 0700.

A path to write to (:func:`walk`, for an output and for ``examples``' DEST): another user may own a
link on it (``/tmp/theirs/out.csv`` pointing at ``~/.ssh/authorized_keys``) or a folder on it, where
they can put such a link at any moment. The path is walked one name at a time from ``/``, each
folder opened without following a link and held; a link is followed only when it and every folder
held at that moment (its folder and the folders above it) are this user's or root's and none of
those folders is writable by every user without being sticky (:func:`others_may_change`); each link
of a chain is judged the same way. The caller then works through the descriptors held, never
through a path looked up again.
"""

from __future__ import annotations

import contextlib
import errno
import os
import pwd
import stat
from pathlib import Path

from ridecalc.errors import InputError

MAX_LINKS = 40  # symbolic links followed on one path (the kernel's limit)
# a folder opened to be walked through (O_PATH: no read permission needed, nothing to read)
DIR_FLAGS = getattr(os, "O_PATH", os.O_RDONLY) | os.O_DIRECTORY | os.O_CLOEXEC


class NotPrivate(OSError):
    """A folder is not this user's alone (or is a link): the message says what to do."""


def open_private(folder: Path, create: bool = False) -> int:
    """A descriptor of ``folder``, opened without following a link and checked on the descriptor:
    a folder of this user's that nobody else may enter (created so when ``create``). Raises
    FileNotFoundError when it is not there, NotPrivate (saying what to do) when it is not private."""
    if create:
        try:
            os.mkdir(folder, 0o700)
        except FileExistsError:
            pass
    hint = (f"remove {folder} if it is yours to remove, or set XDG_RUNTIME_DIR to a folder only you can "
            "enter (e.g. mkdir -m 700 ~/.run && export XDG_RUNTIME_DIR=~/.run)")
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except FileNotFoundError:
        raise
    except OSError as exc:  # ELOOP: a symbolic link; ENOTDIR: a file
        raise NotPrivate(f"{folder} is not a folder of this user's ({exc.strerror}): {hint}") from None
    st = os.fstat(fd)
    if st.st_uid != os.getuid() or (st.st_mode & 0o077) != 0:
        os.close(fd)
        raise NotPrivate(f"{folder} belongs to uid {st.st_uid} with mode {stat.S_IMODE(st.st_mode):04o}, not to "
                         f"this user (uid {os.getuid()}) alone: {hint}")
    return fd


# --- paths another user may have prepared ----------------------------------------------------------
def owner(uid: int) -> str:
    """A user's name for messages, or ``uid N`` when the system does not know it."""
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return f"uid {uid}"


def too_long(path: str | Path) -> InputError:
    return InputError(f"{str(path)[:60]}...: the file name is too long ({len(os.fsencode(str(path)))} "
                      "bytes; a name may have at most 255 bytes and a path 4096)")


def others_may_change(st: os.stat_result) -> str | None:
    """Why someone other than this user or root can replace what the folder ``st`` holds (None: nobody)."""
    if st.st_uid not in (os.geteuid(), 0):
        return f"a folder of another user's ({owner(st.st_uid)})"
    if st.st_mode & stat.S_IWOTH and not st.st_mode & stat.S_ISVTX:
        return "a folder every user may write (and not sticky)"
    return None


class Walk:
    """Where a walk along a path has got to: the folders from ``/`` down, each open and held, and the
    name in the last one with what is there (``st``: not following a link; None when nothing)."""

    def __init__(self) -> None:
        self.fds = [os.open("/", DIR_FLAGS)]
        self.names: list[str] = []
        self.name = "."
        self.st: os.stat_result | None = None
        self.rest: list[str] = []  # names from a folder on the way that is not there (or not a folder)

    @property
    def fd(self) -> int:
        """The folder that holds ``name``."""
        return self.fds[-1]

    def folder(self, depth: int | None = None) -> str:
        return "/" + "/".join(self.names[:depth])

    @property
    def path(self) -> Path:
        return Path(self.folder(), *(self.rest or [self.name]))

    def enter(self, name: str, fd: int) -> None:
        self.fds.append(fd)
        self.names.append(name)

    def up(self) -> None:
        if len(self.fds) > 1:
            os.close(self.fds.pop())
            self.names.pop()

    def foreign(self) -> tuple[str, str] | None:
        """The first folder held that someone else may change, and why (None: all are safe), judged
        on the descriptors as they are now."""
        for depth, fd in enumerate(self.fds):
            why = others_may_change(os.fstat(fd))
            if why is not None:
                return self.folder(depth), why
        return None

    def lstat(self, name: str, shown) -> os.stat_result | None:
        """What ``name`` in the current folder is (not following a link), None when nothing."""
        try:
            return os.stat(name, dir_fd=self.fd, follow_symlinks=False)
        except FileNotFoundError:
            return None
        except OSError as exc:
            if exc.errno == errno.ENAMETOOLONG:
                raise too_long(shown) from None
            if exc.errno == errno.EACCES:
                raise InputError(f"{shown}: the folder {self.folder()} cannot be entered (permission denied)") from None
            return None

    def close(self) -> None:
        for fd in self.fds:
            os.close(fd)
        self.fds = []

    def __enter__(self) -> Walk:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _judge_link(place: Walk, name: str, st: os.stat_result, *, shown) -> None:
    """Refuse a link that someone other than this user or root could have chosen or could re-point."""
    link = os.path.join(place.folder(), name)
    lead = f"{shown}: " if os.path.abspath(str(shown)) == link else f"{shown}: {link} "
    if st.st_uid not in (os.geteuid(), 0):
        raise InputError(f"{lead}is a symbolic link of another user's ({owner(st.st_uid)}); ridecalc does not "
                         "write through it (name another path)")
    found = place.foreign()
    if found is not None:
        raise InputError(f"{lead}is a symbolic link in {found[0]}, {found[1]}; ridecalc does not write through "
                         "a link someone else can replace (name another path)")


def _open_folder_at(place: Walk, name: str, *, shown, create: bool) -> int | None:
    """A descriptor of the folder ``name`` in ``place`` (made first when missing and ``create``), or
    None when it is a link, is missing, or is not a folder (the walk looks again)."""
    for _ in range(2):
        try:
            fd = os.open(name, DIR_FLAGS | os.O_NOFOLLOW, dir_fd=place.fd)
        except FileNotFoundError:
            if not create:
                return None
            with contextlib.suppress(FileExistsError):
                os.mkdir(name, 0o777, dir_fd=place.fd)
            continue
        except OSError as exc:
            if exc.errno == errno.ENAMETOOLONG:
                raise too_long(shown) from None
            if exc.errno == errno.EACCES:
                raise InputError(f"{shown}: the folder {place.folder()} cannot be entered (permission denied)") from None
            return None  # ENOTDIR, ELOOP: a link or a file
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            return fd
        os.close(fd)
        return None
    return None


def walk(path: str | Path, create: bool = False) -> Walk:
    """Walk ``path`` (made absolute and normalised as written) from ``/``, one name at a time: each
    folder opened without following a link and held, each link judged (see the module) before it is
    read and followed, ``..`` in a link's target taken from the folder the link is in. Missing
    folders on the way are made when ``create``; otherwise the walk stops there (``rest``). The
    caller closes the walk (it is a context manager)."""
    try:
        text = os.path.normpath(os.path.abspath(os.fspath(path)))
        os.fsencode(text)
        if "\0" in text:
            raise ValueError
    except (ValueError, UnicodeError):
        raise InputError(f"{str(path)!r}: is not a file name this system can open") from None
    todo = [c for c in reversed(text.split("/")) if c]
    place, links = Walk(), 0
    try:
        while todo:
            name = todo.pop()
            if name == "..":
                place.up()
                continue
            if todo:  # a folder on the way
                fd = _open_folder_at(place, name, shown=path, create=create)
                if fd is not None:
                    place.enter(name, fd)
                    continue
            st = place.lstat(name, path)
            if st is not None and stat.S_ISLNK(st.st_mode):
                links += 1
                if links > MAX_LINKS:
                    raise InputError(f"{path}: too many levels of symbolic links")
                _judge_link(place, name, st, shown=path)
                target = os.readlink(name, dir_fd=place.fd)
                if target.startswith("/"):
                    while len(place.fds) > 1:
                        place.up()
                todo.extend(c for c in reversed(target.split("/")) if c and c != ".")
                continue
            if todo:  # not there, or not a folder
                place.rest = [name, *reversed(todo)]
                return place
            place.name, place.st = name, st
            return place
        place.st = os.fstat(place.fd)  # the path ends in a folder (``/``, or a link's ``..``)
        return place
    except BaseException:
        place.close()
        raise


def open_own_folder(path: str | Path, create: bool = False) -> int:
    """A descriptor of the folder ``path``, which must be this user's own: reached by :func:`walk`
    (so a link on the way only when nobody else can re-point it), made with its missing parents
    when ``create``, opened without following a link and checked on the descriptor. The caller
    closes it."""
    with walk(path, create=create) as place:
        if place.rest:
            raise InputError(f"{path}: {Path(place.folder(), place.rest[0])} is not a folder")
        if place.st is None and create:
            with contextlib.suppress(FileExistsError):
                os.mkdir(place.name, 0o777, dir_fd=place.fd)
        try:
            fd = os.open(place.name, DIR_FLAGS | os.O_NOFOLLOW, dir_fd=place.fd)
        except FileNotFoundError:
            raise InputError(f"{path}: the folder does not exist") from None
        except OSError as exc:
            raise InputError(f"{path}: exists and is not a folder ({exc.strerror})") from None
    st = os.fstat(fd)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.geteuid():
        os.close(fd)
        if not stat.S_ISDIR(st.st_mode):
            raise InputError(f"{path}: exists and is not a folder")
        raise InputError(f"{path}: is a folder of another user's ({owner(st.st_uid)}); name a folder of yours "
                         "or a new one")
    return fd
