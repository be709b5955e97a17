"""``ridecalc serve``: commands handed to a warm server behave as they do in their own process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import CONFIGS, ROOT

from ridecalc import server

pytestmark = pytest.mark.skipif(not server.SUPPORTED, reason="needs Unix sockets passing descriptors")


def _env(runtime, **extra):
    env = {k: v for k, v in os.environ.items() if k != "RIDECALC_NO_SERVER"}
    env.update(XDG_RUNTIME_DIR=str(runtime), **extra)
    return env


def _ridecalc(args, env, cwd=ROOT, **kw):
    return subprocess.run([sys.executable, "-m", "ridecalc", *args], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=300, **kw)


def _start(runtime):
    """A server in the runtime folder ``runtime``: (process, environment, socket, log file)."""
    env = _env(runtime)
    log = runtime / "server.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([sys.executable, "-m", "ridecalc", "serve", "--idle-minutes", "5", "--verbose"],
                                env=env, cwd=runtime, stdout=fh, stderr=fh)
    for _ in range(600):
        found = list(runtime.glob("ridecalc-*/server-*.sock"))
        if found:
            return proc, env, found[0], log
        assert proc.poll() is None, log.read_text()
        time.sleep(0.1)
    raise AssertionError(log.read_text())


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A server in its own runtime folder: (its environment, its socket, its log file)."""
    runtime = tmp_path_factory.mktemp("run")
    runtime.chmod(0o700)
    proc, env, sock, log = _start(runtime)
    yield env, sock, log
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)
    assert not sock.exists()  # it takes its socket with it


def test_status_and_stop():
    import tempfile

    runtime = Path(tempfile.mkdtemp(prefix="rc-"))
    proc, env, sock, _ = _start(runtime)
    status = _ridecalc(["serve", "--status"], env)
    assert status.returncode == 0 and f"pid {proc.pid}" in status.stdout
    stop = _ridecalc(["serve", "--stop"], env)
    assert stop.returncode == 0 and f"pid {proc.pid}" in stop.stderr
    assert proc.wait(timeout=30) == 0 and not sock.exists()
    none = _ridecalc(["serve", "--status"], env)
    assert none.returncode == 1 and "no ridecalc server" in none.stderr


def test_a_served_command_is_the_command(served, tmp_path):
    env, _, log = served
    args = ["solve", "configs/setup2_porpoising.yaml", "-f", "csv", "--speeds", "100,250"]
    here = _ridecalc(args, {**env, "RIDECALC_NO_SERVER": "1"})
    there = _ridecalc(args, env)  # relative path: the worker works in the client's folder
    assert there.returncode == here.returncode == 0
    assert there.stdout == here.stdout and there.stderr == here.stderr
    assert "solve configs/setup2_porpoising.yaml" in log.read_text()  # it went through the server
    # bad input: the same message and exit code; and the client's streams (a file as stdout)
    bad = _ridecalc(["solve", "nowhere.yaml"], env)
    assert bad.returncode == 2 and bad.stderr.strip() == "error: nowhere.yaml: file not found"
    with open(tmp_path / "out.csv", "w") as out:
        subprocess.run([sys.executable, "-m", "ridecalc", "check", str(CONFIGS / "setup1_baseline.yaml"), "-f", "csv"],
                       env=env, cwd=tmp_path, stdout=out, timeout=300, check=True)
    assert (tmp_path / "out.csv").read_text() == _ridecalc(
        ["check", str(CONFIGS / "setup1_baseline.yaml"), "-f", "csv"], {**env, "RIDECALC_NO_SERVER": "1"}).stdout


def test_ctrl_c_reaches_the_worker(served):
    env, _, log = served
    proc = subprocess.Popen([sys.executable, "-m", "ridecalc", "sweep", "configs/setup1_baseline.yaml", "-q"],
                            env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for _ in range(300):  # until the server has handed it to a worker
        if "sweep configs/setup1_baseline.yaml" in log.read_text():
            break
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted" in err, (proc.returncode, err)


def test_other_settings_or_a_dead_server_run_in_their_own_process(served):
    import socket
    import tempfile

    env, _, log = served
    other = _ridecalc(["check", "configs/setup1_baseline.yaml", "-q"], {**env, "NUMBA_OPT": "2"})
    assert other.returncode == 0 and "check configs/setup1_baseline.yaml" not in log.read_text()
    # a stale socket file (its server gone, nobody listens) is passed over
    runtime = tempfile.mkdtemp(prefix="rc-")  # short: a socket's path has at most ~100 characters
    env2 = _env(runtime)
    stale = subprocess.run([sys.executable, "-c", "from ridecalc import server; print(server.address())"],
                           env=env2, capture_output=True, text=True, check=True).stdout.strip()
    os.makedirs(os.path.dirname(stale), mode=0o700)
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.bind(stale)
    s.close()
    res = _ridecalc(["solve", "configs/setup1_baseline.yaml", "-f", "csv", "--speeds", "100"], env2)
    assert res.returncode == 0 and res.stdout.startswith("speed_kph")


def test_the_address_follows_the_installation_and_numba_settings(monkeypatch):
    a = server.address()
    monkeypatch.setenv("NUMBA_OPT", "1")
    b = server.address()
    monkeypatch.setenv("RIDECALC_NO_SERVER", "1")  # not a setting of the computation
    assert b == server.address() and a != b
    monkeypatch.setattr(server, "_settings", lambda: [])
    monkeypatch.setattr("ridecalc.kernel_cache.source_hash", lambda: "0" * 16)
    assert server.address() not in (a, b)  # an edited or upgraded source


def test_a_socket_in_a_folder_others_can_enter_is_not_used(tmp_path, monkeypatch):
    folder = tmp_path / "shared"
    folder.mkdir(mode=0o755)
    folder.chmod(0o755)
    assert not server._private(folder)
    folder.chmod(0o700)
    assert server._private(folder)
    monkeypatch.delenv("RIDECALC_NO_SERVER", raising=False)
    monkeypatch.setattr(server, "_where", lambda: (folder, "server-x.sock"))
    folder.chmod(0o755)
    (folder / "server-x.sock").write_text("")
    assert server.forward(["--version"]) is None  # the command runs in its own process


# --- no door left open (#22) ----------------------------------------------------------------------
def _second_user():
    """runuser's prefix to act as another user (nobody), or a skip saying why it cannot."""
    import shutil

    if os.geteuid() != 0 or shutil.which("runuser") is None or not os.path.exists("/usr/bin/python3"):
        pytest.skip("needs root, runuser and /usr/bin/python3 to act as a second user (nobody)")
    return ["runuser", "-u", "nobody", "--"]


def _shared_tmp():
    """A folder like /tmp (anyone may create names in it, sticky), with a short path."""
    import tempfile

    shared = Path(tempfile.mkdtemp(prefix="rc-"))
    shared.chmod(0o1777)
    return shared


def test_a_planted_link_is_refused_by_the_server_and_passed_over_by_the_client(tmp_path):
    shared = _shared_tmp()
    victim = tmp_path / "dot-ssh"  # a private folder of the victim's that a link points at
    victim.mkdir(mode=0o700)
    planted = shared / f"ridecalc-{os.getuid()}"
    try:
        as_other = _second_user()
        subprocess.run([*as_other, "ln", "-s", str(victim), str(planted)], check=True)
        assert planted.lstat().st_uid != os.getuid()
    except pytest.skip.Exception:
        planted.symlink_to(victim)  # the same refusal, planted by this user
    env = _env(shared)
    started = _ridecalc(["serve", "--idle-minutes", "1"], env)
    assert started.returncode == 2, started.stderr
    assert "XDG_RUNTIME_DIR" in started.stderr and str(planted) in started.stderr
    assert list(victim.iterdir()) == []  # no socket landed in the victim's folder
    res = _ridecalc(["--debug", "solve", "configs/setup1_baseline.yaml", "-f", "csv", "--speeds", "100"], env)
    assert res.returncode == 0 and res.stdout.startswith("speed_kph")
    assert "this command runs in its own process" in res.stderr


def test_a_folder_made_by_another_user_is_refused_with_what_to_do():
    as_other = _second_user()
    shared = _shared_tmp()
    planted = shared / f"ridecalc-{os.getuid()}"
    subprocess.run([*as_other, "mkdir", "-m", "700", str(planted)], check=True)
    started = _ridecalc(["serve", "--idle-minutes", "1"], _env(shared))
    assert started.returncode == 2
    assert "belongs to uid 65534" in started.stderr and "XDG_RUNTIME_DIR" in started.stderr


_FAKE = """
import socket, sys, time
s = socket.socket(socket.AF_UNIX)
s.bind(sys.argv[1]); s.listen(4); s.settimeout(60)
open(sys.argv[2], "w").write("listening")
got = b""
conn, _ = s.accept()
conn.settimeout(3)
try:
    while True:
        part = conn.recv(65536)
        if not part:
            break
        got += part
except OSError:
    pass
open(sys.argv[2], "w").write(f"received {len(got)} bytes")
"""


def test_a_listener_of_another_user_is_sent_nothing(tmp_path):
    as_other = _second_user()
    shared = _shared_tmp()
    env = _env(shared)
    folder, name = (Path(x) for x in subprocess.run(
        [sys.executable, "-c", "from ridecalc import server; f, n = server._where(); print(f); print(n)"],
        env=env, capture_output=True, text=True, check=True).stdout.split())
    folder.mkdir(mode=0o700)  # the victim's own private folder
    theirs = Path(subprocess.run([*as_other, "mktemp", "-d", "-p", str(shared)], capture_output=True, text=True,
                                 check=True).stdout.strip())
    report = theirs / "report"
    fake = subprocess.Popen([*as_other, "/usr/bin/python3", "-c", _FAKE, str(theirs / "s.sock"), str(report)])
    try:
        for _ in range(200):
            if report.exists():
                break
            time.sleep(0.05)
        os.rename(theirs / "s.sock", folder / name)  # the other user's listener, at this user's address
        res = _ridecalc(["check", "configs/setup1_baseline.yaml", "-f", "csv", "--debug"], env)
        assert res.returncode == 0 and "mass.total_kg" in res.stdout  # the command ran, in its own process
        assert "held by uid 65534" in res.stderr
        fake.wait(timeout=30)
        assert report.read_text() == "received 0 bytes"  # argv, environment and streams never reached it
    finally:
        fake.kill()


def test_bad_requests_are_answered_and_an_idle_client_stalls_nobody(served):
    import json
    import socket
    import struct

    env, sock, log = served
    def command(**over):
        req = {"argv": ["--version"], "cwd": "/", "env": {}, "encoding": ["utf-8"] * 3, "umask": 18, "limits": {}}
        return json.dumps(req | over).encode()

    for payload in (b'{"cwd": "/"}', b"[1, 2]", command(argv=[1]), b"not json", b"[" * 100_000,
                    b'{"control": "reboot"}', command(encoding=["\udc80", "utf-8", "utf-8"]),
                    command(encoding=["a\u0000b", "utf-8", "utf-8"]), command(encoding=["rot13"] * 3),
                    command(cwd="/tm\u0000p"), command(env={"A\u0000": "1"}),
                    command(limits={"RLIMIT_CPU": [10**30, 10**30]}), command(umask=True)):
        c = socket.socket(socket.AF_UNIX)
        c.connect(str(sock))
        socket.send_fds(c, [struct.pack(">I", len(payload)) + payload], [0, 1, 2])
        assert c.recv(4) == struct.pack(">i", 2)  # refused, with an answer
        c.close()
    c = socket.socket(socket.AF_UNIX)
    c.connect(str(sock))
    c.sendall(struct.pack(">I", 1 << 30))  # longer than any request may be
    assert c.recv(4) == struct.pack(">i", 2)
    c.close()
    idle = socket.socket(socket.AF_UNIX)
    idle.connect(str(sock))  # says nothing
    try:
        res = _ridecalc(["solve", "configs/setup1_baseline.yaml", "-f", "csv", "--speeds", "100"], env)
        assert res.returncode == 0 and res.stdout.startswith("speed_kph")
        idle.setblocking(False)
        with pytest.raises(BlockingIOError):  # still waiting: the command was served meanwhile
            idle.recv(1)
    finally:
        idle.close()
    assert log.read_text().count("solve configs/setup1_baseline.yaml") >= 1
    assert _ridecalc(["serve", "--status"], env).returncode == 0  # alive after all of it


def test_the_worker_takes_the_client_umask(served, tmp_path):
    env, _, log = served
    out = tmp_path / "private.csv"
    before = log.read_text().count("-o")
    res = subprocess.run([sys.executable, "-m", "ridecalc", "solve", str(CONFIGS / "setup1_baseline.yaml"),
                          "--speeds", "100", "-o", str(out)], env=env, capture_output=True, text=True, timeout=300,
                         preexec_fn=lambda: os.umask(0o077))
    assert res.returncode == 0, res.stderr
    assert log.read_text().count("solve") > before  # served
    assert out.stat().st_mode & 0o777 == 0o600


def test_the_worker_takes_the_client_limits_or_says_it_cannot():
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_CPU)
    wanted = 1000 if soft == resource.RLIM_INFINITY else min(soft, 1000)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # as a worker would, in a child
        ok = server._take_process_state({"umask": 0o027, "limits": {"RLIMIT_CPU": [wanted, hard]}})
        bad = server._take_process_state({"umask": 0o027, "limits": {"RLIMIT_NOSUCH": [1, 1]}})
        os.write(w, f"{ok} {bad} {resource.getrlimit(resource.RLIMIT_CPU)[0]} {os.umask(0)}".encode())
        os._exit(0)
    os.close(w)
    got = os.read(r, 200).decode().split()
    os.waitpid(pid, 0)
    assert got == ["True", "False", str(wanted), str(0o027)]


def test_a_descriptor_argument_runs_alone(served):
    env, _, log = served
    with open(ROOT / "aero_maps" / "gp2_czs.csv") as fh:
        res = subprocess.run([sys.executable, "-m", "ridecalc", "--debug", "map", f"/dev/fd/{fh.fileno()}", "-f",
                              "csv"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=300,
                             pass_fds=(fh.fileno(),))
    assert res.returncode == 0 and "rrh" in res.stdout.lower(), res.stderr
    assert "file descriptor" in res.stderr and "map /dev/fd" not in log.read_text()


def test_the_address_follows_the_installed_dependencies(tmp_path, monkeypatch):
    pkg = tmp_path / "fakedep"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("x = 1\n")
    (pkg / "constructor.py").write_text("y = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(server, "DEPENDENCIES", ("fakedep",))
    a = server.address()
    (pkg / "constructor.py").write_text("y = 22\n")  # an edited dependency
    assert server.address() != a


@pytest.mark.parametrize("arg", ["/dev/fd/3", "/dev//fd/3", "/dev/./fd/3", "--output=/proc/self/fd/4",
                                 "/proc/self/task/123/fd/3", "/proc/42/fd/5"])
def test_every_spelling_of_a_descriptor_runs_alone(arg):
    assert server._names_descriptor(arg)
    assert server.forward(["map", arg]) is None


def test_ordinary_arguments_are_not_descriptors(tmp_path):
    for arg in ("configs/setup1_baseline.yaml", "--speeds=0:290:10", "/dev/null", "fd/3", str(tmp_path)):
        assert not server._names_descriptor(arg)
