"""Another user's links and folders, and a FIFO nobody reads (#39, items 1, 2 and 5).

The attacker is ``nobody`` (their folders and links are made with ``runuser -u nobody``); the victim
is this process (root in CI). The victim's precious file stands for ``~/.ssh/authorized_keys``: every
refused case asserts it is byte for byte what it was. Tests that need a second user skip, saying so,
where this process cannot switch user.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import pytest
from test_hardening import S1, assert_one_line, run_cli

from ridecalc import examples
from ridecalc.analysis import runs
from ridecalc.output import outfile

KEY = "ssh-ed25519 AAAA victim@host\n"
SOLVE = ["solve", S1, "--speeds", "100"]


def as_nobody(*cmd) -> None:
    subprocess.run(["runuser", "-u", "nobody", "--", *map(str, cmd)], check=True, timeout=30)


@pytest.fixture
def world(request):
    """A sticky, world-writable folder like /tmp holding the victim's 0700 home (with its
    ``.ssh/authorized_keys``) and, for the two-user tests, ``theirs``: a folder of nobody's."""
    base = Path(tempfile.mkdtemp(prefix="rc-links-"))
    request.addfinalizer(lambda: shutil.rmtree(base, ignore_errors=True))
    base.chmod(0o1777)
    home = base / "home"
    (home / ".ssh").mkdir(parents=True)
    home.chmod(0o700)
    keys = home / ".ssh" / "authorized_keys"
    keys.write_text(KEY)
    return base, home, keys


@pytest.fixture
def two_users(world):
    if os.geteuid() != 0 or shutil.which("runuser") is None:
        pytest.skip("needs root and runuser to make another user's (nobody's) folders and links")
    base, home, keys = world
    theirs = base / "theirs"
    as_nobody("mkdir", "-m", "0755", theirs)
    return base, home, keys, theirs


def untouched(home: Path, keys: Path, before: list[str]) -> None:
    assert keys.read_text() == KEY and not keys.is_symlink()
    assert sorted(str(p.relative_to(home)) for p in home.rglob("*")) == before


def listing(home: Path) -> list[str]:
    return sorted(str(p.relative_to(home)) for p in home.rglob("*"))


# --- 1. an output is written through a link only when nobody else can choose where it points ---------
def test_another_users_link_in_their_folder_is_refused(two_users, capsys):
    base, home, keys, theirs = two_users
    link = theirs / "out.csv"
    as_nobody("ln", "-s", keys, link)
    before = listing(home)
    code, out, err = run_cli([*SOLVE, "-o", link], capsys)
    assert_one_line(code, out, err, "symbolic link of another user's (nobody)")
    assert str(link) in err
    untouched(home, keys, before)


def test_my_own_link_in_their_folder_is_refused(two_users, capsys):
    base, home, keys, theirs = two_users
    link = theirs / "mine.csv"
    link.symlink_to(keys)  # this user's link, but nobody may replace it at any moment
    before = listing(home)
    code, out, err = run_cli([*SOLVE, "-o", link], capsys)
    assert_one_line(code, out, err, f"in {theirs}, a folder of another user's (nobody)")
    untouched(home, keys, before)


def test_a_chain_through_another_users_link_is_refused(two_users, tmp_path, capsys):
    base, home, keys, theirs = two_users
    as_nobody("ln", "-s", keys, theirs / "next.csv")
    first = tmp_path / "out.csv"
    first.symlink_to(theirs / "next.csv")  # this user's link, in this user's folder, to theirs
    before = listing(home)
    code, out, err = run_cli([*SOLVE, "-o", first], capsys)
    assert_one_line(code, out, err, f"{theirs / 'next.csv'} is a symbolic link of another user's (nobody)")
    untouched(home, keys, before)


def test_another_users_link_to_a_folder_on_the_way_is_refused(two_users, capsys):
    base, home, keys, theirs = two_users
    as_nobody("ln", "-s", home / ".ssh", theirs / "results")
    before = listing(home)
    code, out, err = run_cli([*SOLVE, "-o", theirs / "results" / "authorized_keys"], capsys)
    assert_one_line(code, out, err, "another user's (nobody)")
    untouched(home, keys, before)


def test_a_link_planted_after_the_check_is_refused_when_written(two_users, capsys, monkeypatch):
    """The check before the work found no link; the write judges what is there at that moment."""
    base, home, keys, theirs = two_users
    link = theirs / "late.csv"
    solve = runs.solve

    def solve_then_plant(*args, **kwargs):
        result = solve(*args, **kwargs)
        as_nobody("ln", "-s", keys, link)
        return result

    monkeypatch.setattr(runs, "solve", solve_then_plant)
    before = listing(home)
    code, out, err = run_cli([*SOLVE, "-o", link], capsys)
    assert code == 2 and "another user's (nobody)" in err, err
    untouched(home, keys, before)


def test_a_plain_file_in_their_folder_is_written_in_a_private_temporary_folder(two_users, capsys):
    """No link: the file is written (their folder, the user's choice), its temporary file in a folder
    only this user can enter, so nobody can swap it for a link while it is written."""
    base, home, keys, theirs = two_users
    os.chmod(theirs, 0o777)
    target = theirs / "plain.csv"
    with outfile.atomic(target) as tmp:
        held = os.stat(os.path.dirname(tmp))
        assert held.st_uid == os.geteuid() and stat.S_IMODE(held.st_mode) == 0o700
        assert os.path.realpath(os.path.dirname(tmp)) != str(theirs)
        Path(tmp).write_text("x\n")
    assert target.read_text() == "x\n" and not target.is_symlink()
    assert [p.name for p in theirs.iterdir()] == ["plain.csv"]  # the private folder is gone
    assert run_cli([*SOLVE, "-o", target], capsys)[0] == 0
    assert target.read_text().startswith("speed_kph")


def test_my_link_in_a_folder_every_user_may_write_is_refused(world, capsys):
    base, home, keys = world
    open_folder = base / "open"
    open_folder.mkdir()
    open_folder.chmod(0o777)  # not sticky: anyone may replace the link
    (open_folder / "out.csv").symlink_to(keys)
    code, out, err = run_cli([*SOLVE, "-o", open_folder / "out.csv"], capsys)
    assert_one_line(code, out, err, "every user may write")
    assert keys.read_text() == KEY


def test_my_link_in_my_folders_is_still_written_through(world, tmp_path, capsys):
    base, home, keys = world
    real = tmp_path / "results" / "real.csv"
    real.parent.mkdir()
    real.write_text("old\n")
    (tmp_path / "hop.csv").symlink_to("results/real.csv")
    link = base / "mine.csv"  # this user's link in the sticky folder, then a relative hop
    link.symlink_to(tmp_path / "hop.csv")
    assert run_cli([*SOLVE, "-o", link], capsys)[0] == 0
    assert real.read_text().startswith("speed_kph") and link.is_symlink()
    assert sorted(p.name for p in real.parent.iterdir()) == ["real.csv"]


# --- 2. examples: DEST is made here or is the user's own; nothing inside it is written through ---------
def test_examples_into_another_users_link_is_refused(two_users, capsys):
    base, home, keys, theirs = two_users
    dest = theirs / "examples"
    as_nobody("ln", "-s", home, dest)
    before = listing(home)
    code, out, err = run_cli(["examples", dest], capsys)
    assert_one_line(code, out, err, "symbolic link of another user's (nobody)")
    untouched(home, keys, before)


def test_examples_into_another_users_link_in_a_sticky_folder_is_refused(two_users, capsys):
    base, home, keys, theirs = two_users
    dest = base / "ex"
    as_nobody("ln", "-s", home, dest)
    before = listing(home)
    code, out, err = run_cli(["examples", dest, "--force"], capsys)
    assert_one_line(code, out, err, "(nobody)")
    untouched(home, keys, before)


def test_examples_into_another_users_folder_is_refused(two_users, capsys):
    base, home, keys, theirs = two_users
    code, out, err = run_cli(["examples", theirs], capsys)
    assert_one_line(code, out, err, "is a folder of another user's (nobody)")
    assert list(theirs.iterdir()) == []


def test_examples_force_replaces_a_link_inside_dest_as_an_entry(world, tmp_path, capsys):
    base, home, keys = world
    dest = tmp_path / "ex"
    assert run_cli(["examples", dest], capsys)[0] == 0
    setup = dest / "configs" / "setup1_baseline.yaml"
    setup.unlink()
    setup.symlink_to(keys)
    dangling = dest / "configs" / "gp2_car.yaml"
    dangling.unlink()
    dangling.symlink_to(home / "nothing-here")
    code, out, err = run_cli(["examples", dest], capsys)  # a link, even a dangling one, is there
    assert code == 2 and "--force" in err
    assert run_cli(["examples", dest, "--force"], capsys)[0] == 0
    assert keys.read_text() == KEY and not (home / "nothing-here").exists()
    for f in (setup, dangling):
        assert not f.is_symlink() and f.read_bytes() == (examples.source()["configs"] / f.name).read_bytes()


def test_examples_never_writes_through_a_link_where_a_folder_goes(world, tmp_path, capsys):
    base, home, keys = world
    dest = tmp_path / "ex"
    dest.mkdir()
    (dest / "configs").symlink_to(home / ".ssh")
    before = listing(home)
    for argv in (["examples", dest], ["examples", dest, "--force"]):
        code, out, err = run_cli(argv, capsys)
        assert_one_line(code, out, err, f"{dest / 'configs'}: is a symbolic link where the examples have a folder")
    untouched(home, keys, before)
    assert sorted(p.name for p in dest.iterdir()) == ["configs"]  # nothing written before the refusal


def test_examples_refuses_another_users_folder_inside_dest(two_users, tmp_path, capsys):
    base, home, keys, theirs = two_users
    dest = base / "ex"
    dest.mkdir()
    dest.chmod(0o777)  # this user's, but open to all: nobody made configs/ there
    as_nobody("mkdir", dest / "configs")
    code, out, err = run_cli(["examples", dest, "--force"], capsys)
    assert_one_line(code, out, err, f"{dest / 'configs'}: is a folder of another user's (nobody)")
    assert list((dest / "configs").iterdir()) == []


def test_examples_force_refuses_what_is_not_a_file(world, tmp_path, capsys):
    base, home, keys = world
    dest = tmp_path / "ex"
    (dest / "configs").mkdir(parents=True)
    os.mkfifo(dest / "configs" / "setup1_baseline.yaml")  # opened for writing, it would block
    t0 = time.monotonic()
    code, out, err = run_cli(["examples", dest, "--force"], capsys)
    assert_one_line(code, out, err, "is a FIFO where the examples have a file")
    assert time.monotonic() - t0 < 5
    assert stat.S_ISFIFO(os.lstat(dest / "configs" / "setup1_baseline.yaml").st_mode)


def test_examples_into_my_own_link_to_my_folder(world, tmp_path, capsys):
    base, home, keys = world
    real = tmp_path / "real"
    link = tmp_path / "ex"
    link.symlink_to(real)  # DEST is this user's link to a folder that examples makes
    assert run_cli(["examples", link], capsys)[0] == 0
    assert link.is_symlink() and (real / "configs" / "setup1_baseline.yaml").is_file()


# --- 5. a FIFO nobody reads is refused after a bounded wait; nothing hangs ------------------------------
@pytest.fixture
def unblock():
    """A reader that opens the FIFO late (after 20 s) so that a test that would hang fails instead."""
    timers = []

    def arm(fifo: Path, after_s: float = 20.0):
        def read():
            with open(os.open(fifo, os.O_RDONLY | os.O_NONBLOCK), "rb") as fh:
                time.sleep(0.5)
                fh.read()
        timer = threading.Timer(after_s, read)
        timer.daemon = True
        timer.start()
        timers.append(timer)
    yield arm
    for t in timers:
        t.cancel()


def test_a_fifo_nobody_reads_is_refused_after_a_bounded_wait(tmp_path, capsys, monkeypatch, unblock):
    monkeypatch.setattr(outfile, "FIFO_WAIT_S", 0.5)
    fifo = tmp_path / "p.csv"
    os.mkfifo(fifo)
    unblock(fifo)
    t0 = time.monotonic()
    code, out, err = run_cli([*SOLVE, "-o", fifo], capsys)
    assert_one_line(code, out, err, "nobody reads")
    assert str(fifo) in err and time.monotonic() - t0 < 10
    assert fifo.is_fifo()


def test_the_default_wait_is_a_few_seconds():
    assert 1 <= outfile.FIFO_WAIT_S <= 10


def test_a_reader_that_comes_during_the_wait_gets_the_output(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(outfile, "FIFO_WAIT_S", 5.0)
    fifo = tmp_path / "p.csv"
    os.mkfifo(fifo)
    got = []

    def late_reader():
        time.sleep(0.3)
        with open(fifo, encoding="utf-8") as fh:
            got.append(fh.read())

    reader = threading.Thread(target=late_reader, daemon=True)
    # the command first checks the output, then solves, then opens the FIFO: start the reader only then
    solve = runs.solve
    monkeypatch.setattr(runs, "solve", lambda *a, **k: (reader.start(), solve(*a, **k))[1])
    assert run_cli([*SOLVE, "-o", fifo], capsys)[0] == 0
    reader.join(10)
    assert got and got[0].startswith("speed_kph")


def test_write_text_to_a_fifo_nobody_reads_does_not_hang(tmp_path, monkeypatch, unblock):
    monkeypatch.setattr(outfile, "FIFO_WAIT_S", 0.2)
    fifo = tmp_path / "p.json"
    os.mkfifo(fifo)
    unblock(fifo)
    with pytest.raises(outfile.InputError, match="nobody reads"):
        outfile.write_text(fifo, "{}")
    link = tmp_path / "via.json"  # through this user's link too
    link.symlink_to(fifo)
    with pytest.raises(outfile.InputError, match="nobody reads"):
        outfile.write_text(link, "{}")


def test_a_fifo_in_another_users_folder_is_fed_through_its_descriptor(two_users, capsys):
    """nobody's FIFO in nobody's folder may be fed, but nobody can swap it for a link meanwhile: the
    name written to reaches the FIFO opened and checked."""
    base, home, keys, theirs = two_users
    fifo = theirs / "feed.csv"
    as_nobody("mkfifo", "-m", "0666", fifo)
    got = []

    def read():
        with open(fifo, encoding="utf-8") as fh:
            got.append(fh.read())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    with outfile.atomic(fifo) as name:
        assert os.path.dirname(name) != str(theirs) and os.readlink(name).startswith("/proc/self/fd/")
        fifo.unlink()
        os.symlink(keys, fifo)  # swapped under the writer's feet
        Path(name).write_text("rows\n")
    reader.join(10)
    assert got == ["rows\n"] and keys.read_text() == KEY
