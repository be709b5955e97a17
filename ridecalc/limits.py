"""Memory limits (``ulimit -v``, ``ulimit -d``: RLIMIT_AS, RLIMIT_DATA), seen to before numpy loads.

Under a limit on its address space a command did not fail, it hung: OpenBLAS (numpy and scipy each
load a copy) gives each of its threads a 32 MB buffer when it loads, and retries a failed allocation
for ever (``check``, ``solve`` and ``sweep`` spun at 100 % of a core for over 12 minutes under
``ulimit -v 400000``). Address space is not memory used: glibc reserves 64 MB of it for each thread's
malloc arena, OpenBLAS its buffers, numba a stack per thread, LLVM its code. So the console command,
before it imports anything numeric, when such a limit is set:

- runs OpenBLAS on one thread (``OPENBLAS_NUM_THREADS=1``) and glibc's malloc with two arenas
  (``MALLOC_ARENA_MAX=2``), unless the user set them, for itself and what it starts: ridecalc's
  matrices (4 x 4 to 12 x 12) are too small for OpenBLAS to split across threads, and results are
  byte-identical; a thread of numba's then costs its stack instead of about 80 MB (a sweep with 8
  numba threads needed 998 MB without the cap, 566 MB with it);
- refuses to start when the limit is below what the command needs (:func:`need_bytes`), in one line
  saying both, with exit 2 (bad usage: the command was started where it cannot run); nothing is
  computed and no file written.

What each command needs was measured on the bundled setups: the smallest ``ulimit -v`` under which
it finishes (warm kernel cache, 2 numba threads, the caps above), in :data:`MEASURED_MB`. The
threshold, :data:`NEED_MB`, is that plus about 30 % (a first run, which compiles the kernels, peaked
about 80 MB higher), and a stack for each numba thread beyond the two measured. ``ulimit -d`` counts
only writable private memory: ``solve`` needed 184 MB of it, ``sweep`` 305 MB; its threshold is
:data:`DATA_SHARE` of the other. ``--version``, ``--help`` and ``serve --status``/``--stop`` load
no numerics (40 MB) and are not checked.

A warm server's worker (``ridecalc.server``) is a fork of a process that already holds all of it:
it takes a client's memory limit only when that leaves :data:`WORKER_HEADROOM_MB` beyond what it
holds (measured: ``report`` grew by 281 MB in a worker, ``optimise`` 193, ``sweep`` 175, ``solve``
5), else the client runs the command itself.
"""

from __future__ import annotations

import os

MEASURED_MB = {"check": 435, "solve": 441, "stability": 445, "simulate": 473, "target": 473, "calibrate": 509,
               "sweep --no-time-domain": 509, "lap": 574, "optimise": 610, "sweep": 660, "report": 775}
NEED_MB = {"report": 1000, "sweep": 860, "risk": 860, "serve": 860, "optimise": 800, "lap": 750}
DEFAULT_NEED_MB = 650          # every other command (the largest of them, calibrate, 509 MB)
DATA_SHARE = 0.6               # of NEED_MB, for RLIMIT_DATA (measured 0.42-0.46)
WORKER_HEADROOM_MB = 400       # a served command's growth beyond the warm server it was forked from
MEASURED_THREADS = 2           # numba's threads in the measurement
THREAD_MB = 8                  # a thread's stack when RLIMIT_STACK is unlimited (glibc's default)
_LIMITS = (("RLIMIT_AS", "-v", "virtual memory"), ("RLIMIT_DATA", "-d", "data memory"))
GLOBAL_OPTIONS = ("--scenario",)  # options before the command that take a value (cli.GLOBAL_OPTIONS)


def _resource():
    try:
        import resource
    except ImportError:  # not a Unix
        return None
    return resource


def memory_limits() -> dict[str, int]:
    """The memory limits set on this process: name (``RLIMIT_AS``, ``RLIMIT_DATA``) -> soft limit [bytes]."""
    resource = _resource()
    out = {}
    for name, _, _ in _LIMITS if resource is not None else ():
        try:
            soft, _ = resource.getrlimit(getattr(resource, name))
        except (AttributeError, OSError, ValueError):
            continue
        if soft != resource.RLIM_INFINITY and soft >= 0:
            out[name] = soft
    return out


def numba_threads() -> int:
    """The threads numba's pool starts: ``NUMBA_NUM_THREADS``, else the CPUs this process may use
    (numba's own default)."""
    try:
        n = int(os.environ.get("NUMBA_NUM_THREADS", ""))
    except ValueError:
        n = 0
    if n > 0:
        return n
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _thread_bytes() -> int:
    """A new thread's stack (glibc takes RLIMIT_STACK's soft limit; 8 MB when it is unlimited) and a page."""
    resource = _resource()
    stack = THREAD_MB << 20
    if resource is not None:
        try:
            soft, _ = resource.getrlimit(resource.RLIMIT_STACK)
            if soft != resource.RLIM_INFINITY and soft > 0:
                stack = int(soft)
        except (OSError, ValueError):
            pass
    return stack + 4096


def command(argv: list[str]) -> str | None:
    """The command word of the arguments (``sweep`` of ``-q sweep s.yaml``); None without one."""
    for i, a in enumerate(argv):
        if not a.startswith("-") and not (i > 0 and argv[i - 1] in GLOBAL_OPTIONS):
            return a
    return None


def unchecked(argv: list[str]) -> bool:
    """Whether the arguments load no numerics (help, version, the server's status): no check."""
    if any(a in ("--version", "--help", "-h") for a in argv):
        return True
    cmd = command(argv)
    return cmd is None or (cmd == "serve" and any(a in ("--status", "--stop") for a in argv))


def need_bytes(argv: list[str], name: str = "RLIMIT_AS") -> int:
    """What the command needs of the limit ``name`` (module docstring)."""
    mb = NEED_MB.get(command(argv) or "", DEFAULT_NEED_MB) * (DATA_SHARE if name == "RLIMIT_DATA" else 1.0)
    return int(mb * (1 << 20)) + max(0, numba_threads() - MEASURED_THREADS) * _thread_bytes()


def worker_need_bytes(held: int) -> int:
    """What a served command needs in a worker that holds ``held`` bytes when it is forked."""
    return held + (WORKER_HEADROOM_MB << 20) + max(0, numba_threads() - MEASURED_THREADS) * _thread_bytes()


def _mb(n: int) -> str:
    return f"{n / (1 << 20):,.0f} MB"


def problem(argv: list[str]) -> str | None:
    """The one line to say when a memory limit is below what the command needs (None: it runs)."""
    if unchecked(argv):
        return None
    limits = memory_limits()
    for name, flag, what in _LIMITS:
        need = need_bytes(argv, name)
        if name in limits and limits[name] < need:
            soft, kb = limits[name], -(-need // 1024)
            return (f"ridecalc {command(argv)} needs about {_mb(need)} of {what} (numpy, numba and LLVM loaded) and "
                    f"this process is limited to {_mb(soft)} (ulimit {flag} {soft // 1024}, {name}): run it with "
                    f"ulimit {flag} {kb} or more; nothing was run")
    return None


def cap_threads() -> None:
    """Under a memory limit: OpenBLAS on one thread and malloc with two arenas (module docstring),
    unless the user chose otherwise, for this process and the ones it starts."""
    if not memory_limits():
        return
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # read by OpenBLAS when numpy loads it
    if "MALLOC_ARENA_MAX" not in os.environ:  # glibc read it when this process started
        os.environ["MALLOC_ARENA_MAX"] = "2"
        cap_arenas()


def cap_arenas(n: int = 2) -> None:
    """glibc's malloc with at most ``n`` arenas from now on (the threads that ask for one later;
    mallopt(M_ARENA_MAX)); nothing where the C library is not glibc."""
    try:
        import ctypes

        ctypes.CDLL(None).mallopt(-8, n)  # M_ARENA_MAX
    except (OSError, AttributeError):
        pass


def held_bytes() -> dict[str, int]:
    """What this process holds of each limited quantity: address space (VmSize, for RLIMIT_AS) and
    writable memory (VmData, for RLIMIT_DATA), from /proc/self/status; empty where it cannot be read."""
    out = {}
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key in ("VmSize", "VmData"):
                    out["RLIMIT_AS" if key == "VmSize" else "RLIMIT_DATA"] = int(value.split()[0]) * 1024
    except (OSError, ValueError, IndexError):
        return {}
    return out
