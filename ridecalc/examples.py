"""The bundled car, setups and maps (and a CI recipe), copied out for a user who has only the wheel.

In a wheel they sit in the package as ``ridecalc/examples`` (put there by the build from the
repository's ``configs/``, ``aero_maps/`` and ``examples/``); in a clone or an editable install they
are read from the repository itself, so there is one source for both.

DEST may be prepared by someone else (a link in a shared folder to this user's home, links inside it
to ``~/.ssh``), so it is trusted the way an output is (``privatedir.walk``): DEST is made here or is a
folder of this user's own, reached through links only of this user's or root's; everything inside it
is made and opened by the folder's descriptor without following a link; ``--force`` replaces files
(a link there is replaced as an entry, never written through) and refuses anything else.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
from pathlib import Path

from ridecalc.errors import InputError
from ridecalc.privatedir import open_own_folder, owner

PACKAGE_DIR = Path(__file__).resolve().parent

_DIR = getattr(os, "O_PATH", os.O_RDONLY) | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_NEW = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC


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


def _plan() -> list[tuple[Path, tuple[str, ...]]]:
    """(source file, its place in the copy as names) for every file to copy."""
    plan = []
    for name, src in source().items():
        if src.is_file():  # a notebook
            plan.append((src, (name,)))
            continue
        for f in sorted(src.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts:
                plan.append((f, (name, *f.relative_to(src).parts)))
    return plan


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "a file"


class _Folders:
    """The folders of the copy, each opened by its parent's descriptor without following a link (and
    made there first when ``make``), checked to be this user's folders; kept open until closed."""

    def __init__(self, dest: Path, fd: int, make: bool) -> None:
        self.dest, self.make = dest, make
        self.open: dict[tuple[str, ...], int | None] = {(): fd}

    def fd(self, parts: tuple[str, ...]) -> int | None:
        """The descriptor of the folder ``dest/parts`` (None: not there and not made)."""
        if parts in self.open:
            return self.open[parts]
        parent = self.fd(parts[:-1])
        fd = None
        if parent is not None:
            if self.make:
                with contextlib.suppress(FileExistsError):
                    os.mkdir(parts[-1], 0o777, dir_fd=parent)
            try:
                fd = os.open(parts[-1], _DIR, dir_fd=parent)
            except FileNotFoundError:
                pass
            except OSError:  # ELOOP, ENOTDIR: a link or a file where a folder goes
                st = os.stat(parts[-1], dir_fd=parent, follow_symlinks=False)
                raise InputError(f"{self.dest.joinpath(*parts)}: is {_kind(st.st_mode)} where the examples have a "
                                 "folder; examples never writes through it (remove it, or choose another DEST)") from None
            if fd is not None:
                st = os.fstat(fd)
                if st.st_uid != os.geteuid():
                    os.close(fd)
                    raise InputError(f"{self.dest.joinpath(*parts)}: is a folder of another user's "
                                     f"({owner(st.st_uid)}); examples writes into folders of yours only "
                                     "(choose another DEST)")
        self.open[parts] = fd
        return fd

    def close(self) -> None:
        for parts, fd in self.open.items():
            if parts and fd is not None:
                os.close(fd)


def _there(folders: _Folders, parts: tuple[str, ...]) -> os.stat_result | None:
    """What is at ``dest/parts`` now (not following a link), None when nothing."""
    parent = folders.fd(parts[:-1])
    if parent is None:
        return None
    try:
        return os.stat(parts[-1], dir_fd=parent, follow_symlinks=False)
    except FileNotFoundError:
        return None


def _write(src: Path, parent: int, name: str, *, replace: bool) -> None:
    """Copy ``src`` to ``name`` in the folder ``parent``: created afresh, never opened through a link;
    when ``replace``, written beside it and renamed over it (a link there is replaced, not followed)."""
    data = src.read_bytes()
    tmp = f".{name[:200]}.{secrets.token_hex(4)}.tmp" if replace else name
    fd = os.open(tmp, _NEW, 0o666, dir_fd=parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        if replace:
            os.replace(tmp, name, src_dir_fd=parent, dst_dir_fd=parent)
    except BaseException:  # the file made here (a new one, or the temporary one) goes
        with contextlib.suppress(OSError):
            os.unlink(tmp, dir_fd=parent)
        raise


def _replaceable(dest: Path, folders: _Folders, parts: tuple[str, ...]) -> bool:
    """Whether something is at ``dest/parts`` to replace; refused unless a file or a link."""
    st = _there(folders, parts)
    if st is not None and not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
        raise InputError(f"{dest.joinpath(*parts)}: is {_kind(st.st_mode)} where the examples have a file; "
                         "examples replaces files only (remove it, or choose another DEST)")
    return st is not None


def _refuse_clashes(dest: Path, plan, folders: _Folders, force: bool) -> None:
    """Before anything is written: refuse what cannot be replaced, and, without ``force``, anything there."""
    try:
        clash = [dest.joinpath(*parts) for _, parts in plan if _replaceable(dest, folders, parts)]
    finally:
        folders.close()
    if clash and not force:
        raise InputError(f"{dest}: {len(clash)} file(s) would be overwritten (e.g. {clash[0]}); "
                         "use --force to overwrite them")


def copy(dest: str | Path, force: bool = False) -> list[Path]:
    """Copy the examples into ``dest`` (made here, or a folder of this user's own); refuse to
    overwrite a file unless ``force``, and anything but a file (or a link, replaced as an entry)
    even then."""
    dest = Path(dest)
    plan = _plan()
    fd = open_own_folder(dest, create=True)
    try:
        _refuse_clashes(dest, plan, _Folders(dest, fd, make=False), force)
        folders = _Folders(dest, fd, make=True)
        try:
            for src, parts in plan:
                parent = folders.fd(parts[:-1])
                _write(src, parent, parts[-1], replace=_replaceable(dest, folders, parts))
        finally:
            folders.close()
    except OSError as exc:
        raise InputError(f"{dest}: cannot copy the examples there ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    return [dest.joinpath(*parts) for _, parts in plan]
