"""Memory: a limit on address space (``ulimit -v``) is said in one line, at once, alone or served;
a logger export is read column by column, only the channels asked for."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from ridecalc import limits, server
from ridecalc.errors import InputError
from ridecalc.input.mapfile import read_log

SMALL = 400_000 * 1024  # ulimit -v 400000, as the batch scheduler set


def _limited(which, soft):
    def set_it():
        resource.setrlimit(which, (soft, resource.getrlimit(which)[1]))
    return set_it


def _run(args, limit=SMALL, which=resource.RLIMIT_AS, env=None, cwd=ROOT, timeout=20):
    return subprocess.run([sys.executable, "-m", "ridecalc", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env, preexec_fn=_limited(which, limit))


@pytest.mark.parametrize("args", [["check", "configs/setup1_baseline.yaml"],
                                  ["solve", "configs/setup1_baseline.yaml"],
                                  ["sweep", "configs/setup1_baseline.yaml", "--no-time-domain"]])
def test_a_limit_too_small_is_one_line_at_once_and_nothing_is_written(args, tmp_path):
    out = tmp_path / "out.csv"
    t0 = time.monotonic()
    res = _run([*args, "-o", str(out)])
    assert time.monotonic() - t0 < 10  # it spun for 12 minutes in OpenBLAS's start-up
    assert res.returncode == 2 and res.stdout == "", res
    line = res.stderr.strip()
    need = limits.need_bytes(args)
    assert "\n" not in line and line.startswith(f"error: ridecalc {args[0]} needs about {need >> 20:,} MB of virtual ")
    assert f"limited to 391 MB (ulimit -v 400000, RLIMIT_AS): run it with ulimit -v {need // 1024}" in line
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_data_limit_is_named_too_and_help_and_version_still_answer(tmp_path):
    res = _run(["solve", "configs/setup1_baseline.yaml"], limit=150_000 * 1024, which=resource.RLIMIT_DATA)
    assert res.returncode == 2 and "of data memory" in res.stderr and "(ulimit -d 150000, RLIMIT_DATA)" in res.stderr, res
    from ridecalc import __version__

    version = _run(["--version"])
    assert version.returncode == 0 and version.stdout.strip() == f"ridecalc {__version__}", version
    helped = _run(["solve", "--help"])
    assert helped.returncode == 0 and "SETUP" in helped.stdout, helped


def test_a_limit_large_enough_just_works():
    args = ["solve", "configs/setup1_baseline.yaml", "--speeds", "100,250", "-f", "csv"]
    free = subprocess.run([sys.executable, "-m", "ridecalc", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    need = limits.need_bytes(args)
    res = _run(args, limit=need, timeout=120)
    assert res.returncode == 0 and res.stdout == free.stdout, res.stderr
    assert _run(args, limit=need - (1 << 20)).returncode == 2  # the threshold is the one said


def test_the_thread_caps_apply_under_a_limit_only():
    code = ("import os, sys; from ridecalc import limits; limits.cap_threads(); "
            "print(os.environ.get('OPENBLAS_NUM_THREADS'), os.environ.get('MALLOC_ARENA_MAX'))")
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "MALLOC_ARENA_MAX")}
    free = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=20)
    capped = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=20,
                            preexec_fn=_limited(resource.RLIMIT_AS, 8 << 30))
    mine = subprocess.run([sys.executable, "-c", code], env={**env, "OPENBLAS_NUM_THREADS": "3"}, capture_output=True,
                          text=True, timeout=20, preexec_fn=_limited(resource.RLIMIT_AS, 8 << 30))
    assert (free.stdout.split(), capped.stdout.split(), mine.stdout.split()) == (
        ["None", "None"], ["1", "2"], ["3", "2"])


def test_a_worker_does_not_take_a_limit_below_what_it_holds():
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # as a worker would, in a child
        small = server._take_process_state({"umask": 0o022, "limits": {"RLIMIT_AS": [SMALL, hard]}})
        after = resource.getrlimit(resource.RLIMIT_AS)[0]
        large = server._take_process_state({"umask": 0o022, "limits": {"RLIMIT_AS": [1 << 45, hard]}})
        os.write(w, f"{small} {after == soft} {large}".encode())
        os._exit(0)
    os.close(w)
    got = os.read(r, 200).decode().split()
    os.waitpid(pid, 0)
    assert got == ["False", "True", "True"]


@pytest.mark.skipif(not server.SUPPORTED, reason="needs Unix sockets passing descriptors")
def _wait_for_socket(runtime: Path, proc, log: Path) -> None:
    """Until the server under ``runtime`` listens (up to a minute: it warms its kernels first)."""
    for _ in range(600):
        if list(runtime.glob("ridecalc-*/server-*.sock")):
            return
        assert proc.poll() is None, log.read_text()
        time.sleep(0.1)


def test_a_server_runs_alone_what_its_worker_cannot_honour(tmp_path):
    runtime = Path(tempfile.mkdtemp(prefix="rc-"))  # short: a socket's path has at most ~100 characters
    env = {k: v for k, v in os.environ.items() if k != "RIDECALC_NO_SERVER"}
    env["XDG_RUNTIME_DIR"] = str(runtime)
    log = runtime / "server.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([sys.executable, "-m", "ridecalc", "serve", "--idle-minutes", "2", "--verbose"],
                                env=env, cwd=runtime, stdout=fh, stderr=fh)
    try:
        _wait_for_socket(runtime, proc, log)
        # --version: what hung for ever through the server; it is run by the client itself
        version = _run(["--debug", "--version"], env=env)
        assert version.returncode == 0 and "ridecalc" in version.stdout, version
        assert "cannot take this process's resource limits" in version.stderr
        # too small for ridecalc at all: one line, nothing written, the server not asked
        out = tmp_path / "out.csv"
        small = _run(["solve", "configs/setup1_baseline.yaml", "-o", str(out)], env=env)
        assert small.returncode == 2 and "limited to 391 MB" in small.stderr and not out.exists()
        assert "solve" not in log.read_text()
        # enough alone but not in a worker holding the warm server: run alone, and it works
        alone = _run(["--debug", "solve", "configs/setup1_baseline.yaml", "--speeds", "100", "-o", str(out)],
                     limit=limits.need_bytes(["solve"]), env=env, timeout=120)
        assert alone.returncode == 0 and out.exists(), alone.stderr
        assert "cannot take this process's resource limits" in alone.stderr
        # a generous limit is the worker's
        before = log.read_text().count("solve (client")
        served = _run(["--debug", "solve", "configs/setup1_baseline.yaml", "--speeds", "100", "-f", "csv"],
                      limit=1 << 45, env=env, timeout=120)
        assert served.returncode == 0 and "resource limits" not in served.stderr, served.stderr
        assert served.stdout == out.read_text()
        assert log.read_text().count("solve (client") == before + 1  # a worker ran it
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)


@pytest.mark.skipif(not server.SUPPORTED, reason="needs Unix sockets passing descriptors")
def test_a_worker_whose_client_is_gone_does_not_live_on_even_deaf_to_ctrl_c():
    """The worker of a killed client is interrupted; one that does not stop (here: SIGINT ignored,
    as in a library's loop) is ended HANGUP_GRACE_S later instead of holding the client's streams."""
    runtime = Path(tempfile.mkdtemp(prefix="rc-"))
    env = {k: v for k, v in os.environ.items() if k != "RIDECALC_NO_SERVER"}
    env["XDG_RUNTIME_DIR"] = str(runtime)
    deaf = ("import signal, time, ridecalc.cli\n"
            "from ridecalc import server\n"
            "def main(argv=None):\n"
            "    signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
            "    time.sleep(60)\n"
            "    return 0\n"
            "ridecalc.cli.main = main\n"
            "server.serve(idle_minutes=2, log_requests=True, run=main)\n")
    log = runtime / "server.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([sys.executable, "-c", deaf], env=env, cwd=runtime, stdout=fh, stderr=fh)
    try:
        _wait_for_socket(runtime, proc, log)
        client = subprocess.Popen([sys.executable, "-m", "ridecalc", "check", "x.yaml"], env=env, cwd=ROOT,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        for _ in range(200):
            if "-> worker" in log.read_text():
                break
            time.sleep(0.05)
        worker = int(log.read_text().split("-> worker ")[1].split()[0])
        time.sleep(1.0)  # the worker into its command (deaf by then)
        t0 = time.monotonic()
        client.kill()
        while time.monotonic() - t0 < server.HANGUP_GRACE_S + 5:
            try:
                os.kill(worker, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        gone = time.monotonic() - t0
        assert server.HANGUP_GRACE_S - 1 < gone < server.HANGUP_GRACE_S + 4, gone
        client.communicate(timeout=10)  # its streams, which the worker held, are closed
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)


# --- logs: only the channels asked for ------------------------------------------------------------
def _log(path: Path, n: int, notes: int = 0) -> Path:
    """A MoTeC-style log of ``n`` samples: time, speed, two ride heights, a channel nobody reads and,
    with ``notes``, a text column that wide."""
    t = np.arange(n) * 0.01
    head = ['"Format","MoTeC CSV File"', '"Venue","Sakhir"', "",
            '"Time","Ground Speed","Ride Height Front","Ride Height Rear","Steer"' + (',"Notes"' if notes else ""),
            '"s","km/h","mm","mm","deg"' + (',""' if notes else ""), ""]
    pad = "," + "x" * notes if notes else ""
    rows = [f'"{a:.3f}","{100 + a:.3f}","{20 - a / 100:.3f}","{40 + a / 50:.3f}","{a % 7:.2f}"{pad}' for a in t]
    path.write_text("\n".join(head + rows) + "\n")
    return path


def test_a_log_is_read_only_in_the_channels_asked_for_with_the_same_values(tmp_path):
    log = _log(tmp_path / "run.csv", 500)
    whole = read_log(log)
    some = read_log(log, channels=["ground speed", None, "Ride Height Rear"])
    assert sorted(whole.samples) == [0, 1, 2, 3, 4] and sorted(some.samples) == [0, 1, 3]
    for k in (0, 1, 3):
        assert np.array_equal(some.samples[k], whole.samples[k])
    assert some.column("Ground Speed", "speed")[1] == "km/h"
    with pytest.raises(KeyError, match="not read"):
        some.column("Steer", "steer")
    with pytest.raises(InputError, match=r"run.csv:4: no channel 'Yaw' \(for yaw\); the channels are 'Time'"):
        some.column("Yaw", "yaw")
    # a cell of an unread channel is not looked at; one of a read channel still names its place
    text = log.read_text().replace('"2.000","102.000","19.980","40.040","2.00"', '"2.000","102.000","19.980","40.040","n/a"')
    log.write_text(text)
    assert np.isnan(read_log(log, channels=["Ground Speed"]).samples[1]).sum() == 0
    with pytest.raises(InputError, match=r"run.csv:\d+: column 5 \(Steer\): expected a number, found 'n/a'"):
        read_log(log, channels=["Steer"])


def test_a_wide_unread_text_column_costs_no_memory(tmp_path):
    """60,000 samples beside a 1,500-character note each (93 MB): the channels read are 1.4 MB.
    Read whole (0.9.0), this file took 345 MB before the note was refused as "expected a number"; a
    190 MB log of 6.8 million samples took 5.0 GB. Now it grows by 2 MB."""
    log = _log(tmp_path / "wide.csv", 60_000, notes=1500)
    assert log.stat().st_size > 90e6
    code = ("import json, resource; from ridecalc.input.mapfile import read_log; import numpy;"
            "before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss;"
            f"log = read_log({str(log)!r}, channels=['Ground Speed', 'Ride Height Front']);"
            "after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss;"
            "print(json.dumps([sorted(log.samples), log.samples[1].size, (after - before) // 1024]))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    cols, n, grown_mb = json.loads(res.stdout)
    assert cols == [0, 1, 2] and n == 60_000
    assert grown_mb < 40, res.stdout  # the lines pass one at a time, through a 1 MB read buffer
