"""Error policy.

Interface and data code raise a subclass of :class:`RidecalcError`; the CLI turns each into one
message on stderr and its exit code (0 ok, 1 a check failed, 2 bad usage or input, 3 no
convergence, 70 internal). Physics code never prints. Every specific
error also inherits the built-in kind it is, so callers can catch either.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_NOT_CONVERGED = 3
EXIT_INTERNAL = 70


class RidecalcError(Exception):
    """Base of every error ridecalc raises on purpose."""

    exit_code = EXIT_INTERNAL


class InputError(RidecalcError, ValueError):
    """A file or an option is malformed or holds an impossible value."""

    exit_code = EXIT_BAD_INPUT

    def __init__(self, message: str, problems: list[str] | None = None, key: tuple | None = None):
        self.problems = problems or [message]
        self.key = key  # the key path of the setup file at fault, where one is known
        super().__init__(message)


class ConvergenceError(RidecalcError, ArithmeticError):
    """A solver did not converge (or found no nearby solution)."""

    exit_code = EXIT_NOT_CONVERGED


class CheckFailed(RidecalcError):
    """A check the user asked for (``--fail-if``, ``--fail-on-porpoising``) holds."""

    exit_code = EXIT_CHECK_FAILED


# --- Ctrl-C that a library swallows --------------------------------------------------------------
# A KeyboardInterrupt raised while numba loads or compiles a kernel can land in a ctypes callback,
# which prints "Exception ignored" and carries on: the command would finish as if never stopped.
# The command-line's SIGINT handler therefore also remembers the interrupt; a command checks it
# before it writes an output and before it reports success.
_INTERRUPTED = [False]


def on_interrupt(signum, frame) -> None:
    """SIGINT: remember it, then interrupt as Python does."""
    _INTERRUPTED[0] = True
    raise KeyboardInterrupt


def install_interrupt_handler() -> None:
    """Use :func:`on_interrupt` for SIGINT where Python's own handler is in place (an ignored
    SIGINT, as a background job has, stays ignored); from the main thread only."""
    import signal
    import threading

    _INTERRUPTED[0] = False
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, on_interrupt)
        _quiet_swallowed_interrupts()


def _quiet_swallowed_interrupts() -> None:
    """A Ctrl-C that lands where Python cannot raise it (a ctypes callback, an import lock's weakref
    callback) is remembered by :func:`on_interrupt` and acted on later; Python's "Exception
    ignored ... Traceback" for it is not shown (any other such report still is)."""
    import sys

    previous = sys.unraisablehook
    if getattr(previous, "_ridecalc", False):
        return

    def hook(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            _INTERRUPTED[0] = True
            return
        previous(unraisable)

    hook._ridecalc = True
    sys.unraisablehook = hook


def interrupted() -> bool:
    """Whether a Ctrl-C came since the handler was installed (swallowed on the way or not)."""
    return _INTERRUPTED[0]


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C came and was swallowed on the way."""
    if interrupted():
        raise KeyboardInterrupt
