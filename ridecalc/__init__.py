"""ridecalc: trackside ride-height, aero-balance and porpoising tool for ground-effect cars."""

__version__ = "0.6.0"

from ridecalc import kernel_cache as _kernel_cache  # noqa: E402 - before any kernel is defined

KERNEL_CACHE_DIR = _kernel_cache.install(__version__)

_API = ("load_setup", "solve", "stability", "simulate", "sweep", "lap", "compare", "Result")
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    """The public API (ridecalc.api), imported on first use so that ``ridecalc --version`` stays light."""
    if name in _API:
        from ridecalc import api

        return getattr(api, name)
    raise AttributeError(f"module 'ridecalc' has no attribute {name!r}")
