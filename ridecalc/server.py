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

A worker takes the client's umask and limits; a memory limit (``ulimit -v``, ``-d``) only when it
leaves room beyond the warm server's own size (ridecalc.limits), else the client runs the command
itself: under a limit below what it holds, every allocation of the worker failed and OpenBLAS
retried for ever. A worker whose client went away is interrupted, and ended if it has not stopped
within HANGUP_GRACE_S; a second Ctrl-C at the client stops waiting for the worker.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import re
import signal
import socket
import struct
import sys
import tempfile
import threading
import time
from pathlib import Path

from ridecalc.privatedir import NotPrivate, open_private

_HEADER = struct.Struct(">I")     # the request's length, then the request (JSON)
_REPLY = struct.Struct(">i")      # the worker's exit code
_INTERRUPT, _HANGUP = b"i", b""   # client -> worker: Ctrl-C; the client went away
RUN_ALONE = -(2**31)              # worker -> client: this command cannot be reproduced here; run it yourself
MAX_REQUEST = 1 << 20             # bytes of one request (argv, cwd, environment)
REQUEST_DEADLINE_S = 5.0          # a connection that has not sent its whole request by then is dropped
HANGUP_GRACE_S = 5                # a worker whose client went away has this long [s] to stop on its Ctrl-C
SUPPORTED = (all(hasattr(socket, n) for n in ("AF_UNIX", "send_fds", "SO_PEERCRED"))  # Linux
             and hasattr(os, "O_NOFOLLOW") and os.path.isdir("/proc/self/fd"))
# what the commands import: an upgraded or edited one is another server's
DEPENDENCIES = ("numpy", "scipy", "numba", "llvmlite", "typer", "click", "rich", "yaml", "pydantic", "pydantic_core")
# an argument naming a descriptor of the client's beyond 0-2 (``<(...)`` gives /dev/fd/63): the worker
# does not have it, so such a command runs in its own process
_DESCRIPTOR_ARG = re.compile(r"/dev/fd(/|$)|/proc/(self|thread-self|\d+)(/task/\d+)?/fd(/|$)")


def _names_descriptor(arg: str) -> bool:
    """Whether an argument (or the value of ``--opt=value``) names a descriptor of this process,
    however the path is spelt (``/dev//fd/3``, ``/dev/./fd/3``, relative to the working folder)."""
    for part in {arg, arg.partition("=")[2]} - {""}:
        try:
            norm = os.path.normpath(os.path.abspath(part))
        except (OSError, ValueError):
            return True  # not a path this process can even spell: let the command say so itself
        if _DESCRIPTOR_ARG.match(norm) or _DESCRIPTOR_ARG.search(part):
            return True
    return False


def _settings() -> list[str]:
    return sorted(f"{k}={v}" for k, v in os.environ.items()
                  if k.startswith(("NUMBA_", "RIDECALC_")) and k != "RIDECALC_NO_SERVER")


def dependency_stamp() -> str:
    """The installed dependencies, as files: every module file at the top of each package (path,
    size, modification time), so an upgrade or an edited file is another server's."""
    h = hashlib.sha256()
    for name in DEPENDENCIES:
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is None or not spec.origin:
            h.update(f"{name}:absent".encode())
            continue
        folder = os.path.dirname(spec.origin)
        try:
            entries = sorted(os.scandir(folder), key=lambda e: e.name)
        except OSError:
            entries = []
        for e in entries:
            if e.name.endswith((".py", ".so", ".pyd")):
                try:
                    st = e.stat(follow_symlinks=True)
                except OSError:
                    continue
                h.update(f"{e.path}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
    return h.hexdigest()[:16]


def _where() -> tuple[Path, str]:
    """The server's folder and its socket's name in it, for this installation and environment."""
    from ridecalc import KERNEL_CACHE_DIR, __version__
    from ridecalc.kernel_cache import source_hash

    key = "\0".join([__version__, source_hash(), dependency_stamp(), sys.executable, str(KERNEL_CACHE_DIR),
                     *_settings()])
    base = Path(os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()) / f"ridecalc-{os.getuid()}"
    return base, f"server-{hashlib.sha256(key.encode()).hexdigest()[:16]}.sock"


def address() -> Path:
    """The socket of a server that would run this command as this process would."""
    folder, name = _where()
    return folder / name


def _private(folder: Path) -> bool:
    """The folder is this user's and nobody else's, and not a link (a socket elsewhere is not used)."""
    try:
        os.close(open_private(folder))
    except OSError:
        return False
    return True


def _in(fd: int, name: str) -> str:
    """The path of ``name`` inside the folder open as ``fd``: every use goes through the checked
    descriptor, never through a path looked up again."""
    return f"/proc/self/fd/{fd}/{name}"


def peer_uid(conn: socket.socket) -> int:
    """The user of the process at the other end of a connected Unix socket (SO_PEERCRED)."""
    _, uid, _ = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i")))
    return uid


# --- the client: the ``ridecalc`` command when a server runs ---------------------------------------
def _note(msg: str, verbose: bool) -> None:
    if verbose:
        sys.stderr.write(f"note: {msg}; this command runs in its own process\n")


def _request(request: dict, verbose: bool = False) -> tuple[socket.socket, Path] | None:
    """Send ``request`` and this process's standard streams to this installation's server: the
    open connection and the server's address, or None when no server of this user takes it."""
    if not SUPPORTED:
        return None
    folder, name = _where()
    try:
        fd = open_private(folder)
    except FileNotFoundError:
        return None
    except OSError as exc:
        _note(str(exc), verbose)
        return None
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        conn.settimeout(REQUEST_DEADLINE_S)
        try:
            conn.connect(_in(fd, name))
        finally:
            os.close(fd)
        uid = peer_uid(conn)
        if uid != os.getuid():  # not ours: nothing is sent to it
            conn.close()
            _note(f"the server socket {folder / name} is held by uid {uid}, not by this user", verbose)
            return None
        data = json.dumps(request).encode()
        socket.send_fds(conn, [_HEADER.pack(len(data)) + data], [0, 1, 2])
        conn.settimeout(None)
    except OSError:  # no server behind the socket (a stale file), or a standard stream is closed
        conn.close()
        return None
    return conn, folder / name


def _limits() -> dict[str, list[int]]:
    """This process's resource limits, by name, for the worker to take."""
    import resource

    out = {}
    for name in dir(resource):
        if name.startswith("RLIMIT_"):
            try:
                out[name] = list(resource.getrlimit(getattr(resource, name)))
            except (OSError, ValueError):
                pass
    return out


def forward(argv: list[str]) -> int | None:
    """Run the command in a running server and return its exit code; None when there is no server
    for this installation and environment, or the command cannot run there as it would here (the
    caller then runs the command itself). ``--debug`` says why a server was passed over."""
    if os.environ.get("RIDECALC_NO_SERVER"):
        return None
    verbose = "--debug" in argv
    if any(_names_descriptor(a) for a in argv):
        _note("an argument names a file descriptor the server cannot have", verbose)
        return None
    try:
        streams = (sys.stdin, sys.stdout, sys.stderr)
        umask = os.umask(0o022)
        os.umask(umask)
        sent = _request({"argv": list(argv), "cwd": os.getcwd(), "env": dict(os.environ),
                         "encoding": [getattr(s, "encoding", None) or "utf-8" for s in streams],
                         "umask": umask, "limits": _limits()}, verbose)
    except OSError:  # the working folder is gone: the command says so itself
        return None
    if sent is None:
        return None
    conn, path = sent
    interrupts = []

    def interrupt(*_):  # the first Ctrl-C is the worker's; a second stops waiting for it (it then ends too)
        interrupts.append(True)
        if len(interrupts) > 1:
            raise KeyboardInterrupt
        _send(conn, _INTERRUPT)

    previous = signal.signal(signal.SIGINT, interrupt)
    try:
        reply = _recv_exact(conn, _REPLY.size)
    finally:
        signal.signal(signal.SIGINT, previous)
        conn.close()
    if reply is None:
        sys.stderr.write(f"error: the ridecalc server ({path}) ended without finishing the command; "
                         "run it again with RIDECALC_NO_SERVER=1\n")
        return 70
    code = _REPLY.unpack(reply)[0]
    if code == RUN_ALONE:
        _note("the server cannot take this process's resource limits", verbose)
        return None
    return code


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

    from ridecalc import api, examples  # noqa: F401 - the CLI is loaded already: it started the server
    from ridecalc.analysis import (  # noqa: F401
        comparison, lap_time, porpoising, ride_height_sweep, runs, simulation, stability_analysis, study)
    from ridecalc.input.config import load_setup
    from ridecalc.output import report  # noqa: F401

    setup = load_setup(examples.source()["configs"] / "setup2_porpoising.yaml")  # numba's set-up
    runs.solve([setup], [100.0, 200.0])
    from numba.np.ufunc import parallel

    assert not parallel._is_initialized, "the server started numba's thread pool"


_RUN: list = [None]  # the command line's entry point (argv -> exit code), given by whoever serves


def serve(idle_minutes: float = 60.0, log=None, log_requests: bool = False, run=None) -> int:
    """Serve this user's ridecalc commands until stopped (Ctrl-C, SIGTERM) or idle that long;
    ``log`` tells when it is ready and when it stops (and, with ``log_requests``, each command).
    ``run`` is what runs a command in a worker (``ridecalc.cli.main``: the CLI hands itself over,
    so that this module does not import the layer above it)."""
    if run is None:
        raise ValueError("serve: give run, the command line's entry point (argv -> exit code)")
    _RUN[0] = run
    log = log or (lambda msg: sys.stderr.write(msg + "\n"))
    log_one = log if log_requests else (lambda msg: None)
    folder, name = _where()
    try:
        fd = open_private(folder, create=True)
    except OSError as exc:
        sys.stderr.write(f"error: no server started: {exc.strerror if not isinstance(exc, NotPrivate) else exc}\n")
        return 2
    try:
        return _serve_in(fd, folder, name, idle_minutes, log, log_one)
    finally:
        os.close(fd)


def _serve_in(fd: int, folder: Path, name: str, idle_minutes: float, log, log_one) -> int:
    import selectors

    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        probe.connect(_in(fd, name))
        log(f"a ridecalc server for this installation already runs on {folder / name}")
        return 0
    except OSError:
        pass
    finally:
        probe.close()
    t0 = time.perf_counter()
    warm()
    tmp = f".{name}.{os.getpid()}"
    try:
        os.unlink(tmp, dir_fd=fd)
    except FileNotFoundError:
        pass
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(_in(fd, tmp))
    os.replace(tmp, name, src_dir_fd=fd, dst_dir_fd=fd)  # the socket appears when it is ready to serve
    mine = os.stat(name, dir_fd=fd, follow_symlinks=False)
    listener.listen(16)
    listener.setblocking(False)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # workers are reaped by the system
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    log(f"ridecalc server ready in {time.perf_counter() - t0:.1f} s on {folder / name}: commands of this user "
        f"now start warm (stop: Ctrl-C; it stops by itself after {idle_minutes:g} idle minutes)")
    sel = selectors.DefaultSelector()
    sel.register(listener, selectors.EVENT_READ)
    pending: dict[socket.socket, _Pending] = {}
    last = checked = time.monotonic()
    try:
        while True:
            for key, _ in sel.select(timeout=1.0):
                if key.fileobj is listener:
                    _accept(listener, sel, pending, log_one)
                    continue
                conn = key.fileobj
                try:
                    request = pending[conn].read(conn)
                except Exception:  # noqa: BLE001 - no request may harm the server
                    request = False
                if request is None:
                    continue  # more to come
                p = pending.pop(conn)
                sel.unregister(conn)
                last = time.monotonic()
                try:
                    told = _dispatch(conn, listener, p, request, log_one, fd)
                except Exception as exc:  # noqa: BLE001 - no request may harm the server
                    log(f"ridecalc server: a request was refused ({type(exc).__name__})")
                    p.close(conn)
                    told = None
                if told == "stop":
                    log("ridecalc server: stopped (ridecalc serve --stop)")
                    return 0
            now = time.monotonic()
            for conn in [c for c, p in pending.items() if now > p.deadline]:  # idle or cut short
                log_one("ridecalc server: a request was dropped (not sent in time)")
                sel.unregister(conn)
                pending.pop(conn).close(conn)
            if now - checked > 5.0:
                checked = now
                if now - last > idle_minutes * 60 or _where() != (folder, name) or not _still(fd, name, mine):
                    log("ridecalc server: stopping (idle, or the installation changed)")
                    return 0
    except KeyboardInterrupt:
        log("ridecalc server: stopped")
        return 0
    finally:
        listener.close()
        for conn, p in pending.items():
            p.close(conn)
        if _still(fd, name, mine):  # not a newer server's socket; never through a link
            try:
                os.unlink(name, dir_fd=fd)
            except OSError:
                pass


def _still(fd: int, name: str, mine: os.stat_result) -> bool:
    """Whether ``name`` in the folder is still this server's socket (not a newer one's, not a link)."""
    try:
        return os.path.samestat(os.stat(name, dir_fd=fd, follow_symlinks=False), mine)
    except OSError:
        return False


class _Pending:
    """A connection whose request is still arriving (read without blocking, so no client stalls another)."""

    def __init__(self, pid: int):
        self.pid = pid
        self.buf = b""
        self.fds: list[int] = []
        self.deadline = time.monotonic() + REQUEST_DEADLINE_S

    def close(self, conn: socket.socket) -> None:
        for fd in self.fds:
            os.close(fd)
        self.fds = []
        conn.close()

    def read(self, conn: socket.socket):
        """The request once it is whole (a dict), ``False`` when it is refused, None meanwhile."""
        try:
            msg, fds, _, _ = socket.recv_fds(conn, 1 << 16, 3)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            msg, fds = b"", []
        self.fds += fds
        self.buf += msg
        if len(self.fds) > 3:
            return False
        if len(self.buf) >= _HEADER.size:
            n = _HEADER.unpack(self.buf[:_HEADER.size])[0]
            if n > MAX_REQUEST:
                return False
            if len(self.buf) >= _HEADER.size + n:
                try:
                    return json.loads(self.buf[_HEADER.size:_HEADER.size + n])
                except (ValueError, RecursionError):
                    return False
        return False if not msg else None  # the client hung up before the whole request


def _accept(listener: socket.socket, sel, pending: dict, log) -> None:
    import selectors

    try:
        conn, _ = listener.accept()
    except (BlockingIOError, InterruptedError, OSError):
        return
    try:
        pid, uid, _ = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                                          struct.calcsize("3i")))
    except OSError:
        conn.close()
        return
    if uid != os.getuid():  # the folder is private, so this cannot happen; refuse all the same
        log(f"ridecalc server: refused a connection of uid {uid}")
        conn.close()
        return
    conn.setblocking(False)
    pending[conn] = _Pending(pid)
    sel.register(conn, selectors.EVENT_READ)


def validate(request) -> str | None:
    """What is wrong with a request (None when it is one this server takes)."""
    if not isinstance(request, dict):
        return f"expected an object, found {type(request).__name__}"
    if "control" in request:
        return None if set(request) == {"control"} and request["control"] in ("pid", "stop") else "bad control request"
    need = {"argv": list, "cwd": str, "env": dict, "encoding": list, "umask": int, "limits": dict}
    for key, kind in need.items():
        if not isinstance(request.get(key), kind) or isinstance(request.get(key), bool):
            return f"{key}: expected {kind.__name__}"
    if set(request) != set(need):
        return f"unexpected keys {sorted(set(request) - set(need))}"
    if not all(isinstance(a, str) for a in request["argv"]):
        return "argv: expected strings"
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in request["env"].items()):
        return "env: expected strings"
    if len(request["encoding"]) != 3 or not all(isinstance(e, str) for e in request["encoding"]):
        return "encoding: expected three names"
    import codecs

    try:
        if not all(codecs.lookup(e)._is_text_encoding for e in request["encoding"]):
            return "encoding: expected text encodings"
    except (LookupError, ValueError, UnicodeError) as exc:
        return f"encoding: {exc}"
    texts = [request["cwd"], *request["argv"], *request["env"], *request["env"].values()]
    if any("\0" in t for t in texts):
        return "a NUL character in argv, cwd or env"
    try:
        for t in texts:
            os.fsencode(t)
    except UnicodeError:
        return "argv, cwd or env: not a file-system string"
    if not 0 <= request["umask"] <= 0o777:
        return "umask: expected 0 to 0o777"
    for k, v in request["limits"].items():
        if not (isinstance(k, str) and k.startswith("RLIMIT_") and isinstance(v, list) and len(v) == 2
                and all(isinstance(x, int) and not isinstance(x, bool) and -1 <= x < 2**64 for x in v)):
            return f"limits: {k!r} expected two whole numbers"
    return None


def _dispatch(conn: socket.socket, listener: socket.socket, p: _Pending, request, log, folder_fd: int) -> str | None:
    """One whole request: a command for a worker, or a control request (``"stop"`` when told to)."""
    conn.setblocking(True)
    problem = "not a whole request" if request is False else validate(request)
    if problem is None and "control" not in request and len(p.fds) != 3:
        problem = "expected the three standard streams"
    if problem is not None:
        log(f"ridecalc server: a request was refused ({problem})")
        _send(conn, _REPLY.pack(2))
        p.close(conn)
        return None
    if "control" in request:
        _send(conn, _REPLY.pack(os.getpid() if request["control"] == "pid" else 0))
        p.close(conn)
        return "stop" if request["control"] == "stop" else None
    sys.stdout.flush()
    sys.stderr.flush()
    fds, p.fds = p.fds, []
    child = os.fork()
    if child == 0:  # the worker
        try:
            os.close(folder_fd)  # the server's own: no command may reach it as /dev/fd/N
            code = _work(conn, listener, fds, request)
        except BaseException:  # noqa: BLE001 - a worker must never return into the server's loop
            code = 70
        os._exit(code)
    for fd in fds:
        os.close(fd)
    conn.close()
    log(f"ridecalc server: {' '.join(request['argv'][:2])} (client {p.pid}) -> worker {child}")
    return None


def _take_process_state(request: dict) -> bool:
    """The client's umask and resource limits, in the worker; False when a limit cannot be taken,
    or is one of memory (``ulimit -v``, ``-d``) below what the command needs in this worker: it is a
    fork of the warm server and already holds numpy, numba and LLVM (ridecalc.limits). Taken, such
    a limit would make every allocation fail, and OpenBLAS retries a failed one for ever."""
    import resource

    from ridecalc import limits

    held = limits.held_bytes()
    memory = {name: soft for name, (soft, _) in request["limits"].items()
              if name in held and soft != resource.RLIM_INFINITY and soft >= 0}
    if any(soft < limits.worker_need_bytes(held[name]) for name, soft in memory.items()):
        return False
    if memory:
        limits.cap_arenas()  # as the client capped its own (ridecalc.limits)
    os.umask(request["umask"])
    for name, (soft, hard) in request["limits"].items():
        which = getattr(resource, name, None)
        if which is None:
            return False
        try:
            if resource.getrlimit(which) != (soft, hard):
                resource.setrlimit(which, (soft, hard))
        except (OSError, ValueError):
            return False
    return True


def _work(conn: socket.socket, listener: socket.socket, fds: list[int], request: dict) -> int:
    import atexit
    import io

    atexit._clear()  # the server's own; the command's (a helper process to stop) run at the end
    listener.close()
    if not _take_process_state(request):
        _send(conn, _REPLY.pack(RUN_ALONE))
        return 0
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGALRM, signal.SIG_DFL)  # what ends a worker its client left (see watch)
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
                # nobody waits for it now: a command stuck where a Ctrl-C is never seen (inside a
                # library) must not live on as an orphan holding the client's streams. SIGALRM's
                # default action ends the process, whatever its threads hold (the GIL included)
                signal.alarm(HANGUP_GRACE_S)
                return

    conn.settimeout(None)
    threading.Thread(target=watch, daemon=True).start()
    try:
        code = _RUN[0](request["argv"])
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
