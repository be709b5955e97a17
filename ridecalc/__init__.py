"""ridecalc: trackside ride-height, aero-balance and porpoising tool for ground-effect cars."""

from ridecalc.install import VERSION as __version__  # noqa: E402 - the one place the version is written


def _interrupted_at_start() -> None:
    """A Ctrl-C while the command itself is still loading is an "interrupted" and exit 130, as
    everywhere later, not a traceback (the console command's own guard is not in place yet). In a
    notebook or a script that imports ridecalc, the KeyboardInterrupt is theirs."""
    import os
    import sys

    if os.path.basename(sys.argv[0] if sys.argv else "") in ("ridecalc", "-m", "__main__.py"):
        sys.stderr.write("interrupted\n")
        raise SystemExit(130) from None


try:
    from ridecalc import kernel_cache as _kernel_cache  # noqa: E402 - before any kernel is defined

    KERNEL_CACHE_DIR = _kernel_cache.install(__version__)
except KeyboardInterrupt:
    _interrupted_at_start()
    raise

_API = ("load_setup", "set_values", "solve", "stability", "simulate", "sweep", "lap", "compare", "target", "optimise", "calibrate", "report", "scenario",
        "check", "map_info", "Result", "Rule", "Verdict", "judge", "risk")
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    """The public API (ridecalc.api), imported on first use so that ``ridecalc --version`` stays light."""
    if name in _API:
        from ridecalc import api

        return getattr(api, name)
    raise AttributeError(f"module 'ridecalc' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))
