"""A resident ridecalc that keeps the imports and compiled kernels loaded (``ridecalc serve``).

A command pays about 0.6-0.9 s before it computes anything: numpy, numba and the configuration
models to import, numba's code generator to set up, the kernels to load from the cache. With a
server running, the ``ridecalc`` command only forwards its arguments, working folder, environment
and its three standard streams (the file descriptors themselves, over a Unix socket) to it; the
server forks a worker, already warm, that runs the command exactly as the command would (same
code, same streams, so a terminal stays a terminal, and the same exit code) and exits.

Opt-in and private: nothing starts a server but ``ridecalc serve``; the socket lives in a folder
only its user can enter (``$XDG_RUNTIME_DIR`` or the temporary folder) and the server serves only
its own user. Its name holds a hash of the installed source, the Python that runs it, the kernel
cache and every ``NUMBA_*``/``RIDECALC_*`` setting, so an edited or upgraded ridecalc, another
venv or other numba settings never reach an old server: they run in their own process, as they
would without one. ``RIDECALC_NO_SERVER=1`` runs a command in its own process regardless.

The server itself never runs a command nor a parallel kernel (a fork of a process whose thread
pool runs would inherit a dead pool); each worker starts its own.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import struct
import sys
import tempfile
import threading
import time
from pathlib import Path

_HEADER = struct.Struct(">I")     # the request's length, then the request (JSON)
_REPLY = struct.Struct(">i")      # the worker's exit code
_INTERRUPT, _HANGUP = b"i", b""   # client -> worker: Ctrl-C; the client went away
SUPPORTED = all(hasattr(socket, n) for n in ("AF_UNIX", "send_fds", "SO_PEERCRED"))  # Linux


def _settings() -> list[str]:
    return sorted(f"{k}={v}" for k, v in os.environ.items()
                  if k.startswith(("NUMBA_", "RIDECALC_")) and k != "RIDECALC_NO_SERVER")


def address() -> Path:
    """The socket of a server that would run this command as this process would."""
    from ridecalc import KERNEL_CACHE_DIR, __version__
    from ridecalc.kernel_cache import source_hash

    key = "\0".join([__version__, source_hash(), sys.executable, str(KERNEL_CACHE_DIR), *_settings()])
    base = Path(os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()) / f"ridecalc-{os.getuid()}"
    return base / f"server-{hashlib.sha256(key.encode()).hexdigest()[:16]}.sock"


def _private(folder: Path) -> bool:
    """The folder is this user's and nobody else's (a socket elsewhere is not used)."""
    try:
        st = folder.stat()
    except OSError:
        return False
    return st.st_uid == os.getuid() and (st.st_mode & 0o077) == 0


# --- the client: the ``ridecalc`` command when a server runs ---------------------------------------
def _request(request: dict) -> tuple[socket.socket, Path] | None:
    """Send ``request`` and this process's standard streams to this installation's server: the
    open connection and the server's address, or None when no server takes it."""
    if not SUPPORTED:
        return None
    path = address()
    if not path.exists() or not _private(path.parent):
        return None
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        conn.connect(str(path))
        data = json.dumps(request).encode()
        socket.send_fds(conn, [_HEADER.pack(len(data)) + data], [0, 1, 2])
    except OSError:  # no server behind the socket (a stale file), or a standard stream is closed
        conn.close()
        return None
    return conn, path


def forward(argv: list[str]) -> int | None:
    """Run the command in a running server and return its exit code; None when there is no server
    for this installation and environment (the caller then runs the command itself)."""
    if os.environ.get("RIDECALC_NO_SERVER"):
        return None
    try:
        streams = (sys.stdin, sys.stdout, sys.stderr)
        sent = _request({"argv": list(argv), "cwd": os.getcwd(), "env": dict(os.environ),
                         "encoding": [getattr(s, "encoding", None) or "utf-8" for s in streams]})
    except OSError:  # the working folder is gone: the command says so itself
        return None
    if sent is None:
        return None
    conn, path = sent
    previous = signal.signal(signal.SIGINT, lambda *_: _send(conn, _INTERRUPT))
    try:
        reply = _recv_exact(conn, _REPLY.size)
    finally:
        signal.signal(signal.SIGINT, previous)
        conn.close()
    if reply is None:
        sys.stderr.write(f"error: the ridecalc server ({path}) ended without finishing the command; "
                         "run it again with RIDECALC_NO_SERVER=1\n")
        return 70
    return _REPLY.unpack(reply)[0]


def control(what: str) -> int | None:
    """Ask this installation's server to ``"stop"`` (0 when it was told), or for its ``"pid"``;
    None when none runs."""
    sent = _request({"control": what})
    if sent is None:
        return None
    conn, _ = sent
    try:
        reply = _recv_exact(conn, _REPLY.size)
    except OSError:
        return None
    finally:
        conn.close()
    return None if reply is None else _REPLY.unpack(reply)[0]


def _send(conn: socket.socket, what: bytes) -> None:
    try:
        conn.sendall(what)
    except OSError:
        pass


def _recv_exact(conn: socket.socket, n: int) -> bytes | None:
    buf = b""
    while len(buf) < n:
        try:
            part = conn.recv(n - len(buf))
        except InterruptedError:  # pragma: no cover - recv is retried by Python (PEP 475)
            continue
        if not part:
            return None
        buf += part
    return buf


# --- the server ------------------------------------------------------------------------------------
def warm() -> None:
    """Import what the commands import and load the serial kernels a command starts with; no
    parallel kernel is called (see the module)."""
    import rich.console  # noqa: F401
    import rich.progress  # noqa: F401
    import rich.table  # noqa: F401

    from ridecalc import api, cli, examples  # noqa: F401
    from ridecalc.analysis import (  # noqa: F401
        comparison, lap_time, porpoising, ride_height_sweep, runs, simulation, stability_analysis, study)
    from ridecalc.input.config import load_setup
    from ridecalc.output import report  # noqa: F401

    setup = load_setup(examples.source()["configs"] / "setup2_porpoising.yaml")  # numba's set-up
    runs.solve([setup], [100.0, 200.0])
    from numba.np.ufunc import parallel

    assert not parallel._is_initialized, "the server started numba's thread pool"


def serve(idle_minutes: float = 60.0, log=None, log_requests: bool = False) -> int:
    """Serve this user's ridecalc commands until stopped (Ctrl-C, SIGTERM) or idle that long;
    ``log`` tells when it is ready and when it stops (and, with ``log_requests``, each command)."""
    log = log or (lambda msg: sys.stderr.write(msg + "\n"))
    log_one = log if log_requests else (lambda msg: None)
    path = address()
    if len(str(path)) > 100:  # the limit of a Unix socket's address is 104-108 bytes
        sys.stderr.write(f"error: the server's socket path {path} is too long; set XDG_RUNTIME_DIR to a "
                         "shorter folder\n")
        return 2
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    if not _private(path.parent):
        sys.stderr.write(f"error: {path.parent} is not private to this user; no server started\n")
        return 2
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        probe.connect(str(path))
        log(f"a ridecalc server for this installation already runs on {path}")
        return 0
    except OSError:
        pass
    finally:
        probe.close()
    t0 = time.perf_counter()
    warm()
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.unlink(missing_ok=True)
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(tmp))
    os.replace(tmp, path)  # the socket appears when it is ready to serve
    mine = path.stat()
    listener.listen(16)
    listener.settimeout(5.0)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # workers are reaped by the system
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    log(f"ridecalc server ready in {time.perf_counter() - t0:.1f} s on {path}: commands of this user "
        f"now start warm (stop: Ctrl-C; it stops by itself after {idle_minutes:g} idle minutes)")
    last = time.monotonic()
    try:
        while True:
            try:
                conn, _ = listener.accept()
            except socket.timeout:
                if time.monotonic() - last > idle_minutes * 60 or address() != path or not path.exists():
                    log("ridecalc server: stopping (idle, or the installation changed)")
                    return 0
                continue
            last = time.monotonic()
            if _serve_one(conn, listener, log_one) == "stop":
                log("ridecalc server: stopped (ridecalc serve --stop)")
                return 0
    except KeyboardInterrupt:
        log("ridecalc server: stopped")
        return 0
    finally:
        listener.close()
        try:
            if os.path.samestat(path.stat(), mine):  # not a newer server's socket
                path.unlink()
        except OSError:
            pass


def _serve_one(conn: socket.socket, listener: socket.socket, log) -> str | None:
    """One request: a command for a worker, or a control request (returns ``"stop"`` when told to)."""
    conn.settimeout(10.0)
    fds: list[int] = []
    try:
        pid, uid, _ = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i")))
        msg, fds, _, _ = socket.recv_fds(conn, 1 << 16, 3)
        if uid != os.getuid() or len(fds) != 3 or len(msg) < _HEADER.size:
            raise OSError("not a request of this user")
        n = _HEADER.unpack(msg[:_HEADER.size])[0]
        body = msg[_HEADER.size:]
        while len(body) < n:
            more = conn.recv(n - len(body))
            if not more:
                raise OSError("request cut short")
            body += more
        request = json.loads(body)
    except (OSError, ValueError) as exc:
        log(f"ridecalc server: a request was refused ({exc})")
        for fd in fds:
            os.close(fd)
        conn.close()
        return None
    if "control" in request:
        for fd in fds:
            os.close(fd)
        _send(conn, _REPLY.pack(os.getpid() if request["control"] == "pid" else 0))
        conn.close()
        return "stop" if request["control"] == "stop" else None
    sys.stdout.flush()
    sys.stderr.flush()
    child = os.fork()
    if child == 0:  # the worker
        try:
            code = _work(conn, listener, fds, request)
        except BaseException:  # noqa: BLE001 - a worker must never return into the server's loop
            code = 70
        os._exit(code)
    for fd in fds:
        os.close(fd)
    conn.close()
    log(f"ridecalc server: {' '.join(request['argv'][:2])} (client {pid}) -> worker {child}")
    return None


def _work(conn: socket.socket, listener: socket.socket, fds: list[int], request: dict) -> int:
    import atexit
    import io

    atexit._clear()  # the server's own; the command's (a helper process to stop) run at the end
    listener.close()
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    import fcntl

    high = [fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in fds]  # out of 0-2's way first: a
    for fd in fds:                                              # received one may be numbered 0-2
        os.close(fd)
    for target, fd in enumerate(high):
        os.dup2(fd, target)
        os.close(fd)
    enc = request.get("encoding") or ["utf-8"] * 3
    sys.stdin = io.TextIOWrapper(io.FileIO(0, "r", closefd=False), encoding=enc[0])
    sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), encoding=enc[1], line_buffering=os.isatty(1))
    sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), encoding=enc[2], line_buffering=True,
                                  errors="backslashreplace")
    try:
        os.chdir(request["cwd"])
    except OSError as exc:
        sys.stderr.write(f"error: cannot work in {request['cwd']}: {exc.strerror}\n")
        sys.stderr.flush()
        _send(conn, _REPLY.pack(2))
        return 2
    os.environ.clear()
    os.environ.update(request["env"])
    sys.argv = ["ridecalc", *request["argv"]]

    done = threading.Event()

    def watch():  # the client's Ctrl-C, or the client gone: interrupt the command
        while not done.is_set():
            try:
                got = conn.recv(1)
            except OSError:
                got = _HANGUP
            if done.is_set():
                return
            if got in (_INTERRUPT, _HANGUP):
                os.kill(os.getpid(), signal.SIGINT)
            if got == _HANGUP:
                return

    conn.settimeout(None)
    threading.Thread(target=watch, daemon=True).start()
    try:
        from ridecalc.cli import main as cli_main

        code = cli_main(request["argv"])
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        code = 130
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    done.set()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except OSError:
            pass
    _send(conn, _REPLY.pack(int(code)))
    return int(code)
