"""A folder only this user can enter, opened and checked without following links.

The server's socket and, where the user's cache cannot be written, the compiled kernels live in a
folder under a shared temporary folder (``/tmp/ridecalc-<uid>``). Another user may have made that
name first: as a folder of their own (and put a fake server or a poisoned kernel in it), or as a
link to a folder of this user's (so that a socket lands in ``~/.ssh``). So the name is opened
without following a link and the *descriptor* is checked: a folder, this user's, mode 0700.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path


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
