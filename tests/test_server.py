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
    monkeypatch.setattr(server, "address", lambda: folder / "server-x.sock")
    folder.chmod(0o755)
    (folder / "server-x.sock").write_text("")
    assert server.forward(["--version"]) is None  # the command runs in its own process
