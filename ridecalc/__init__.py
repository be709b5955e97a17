"""ridecalc: trackside ride-height, aero-balance and porpoising tool for ground-effect cars."""

__version__ = "0.2.0"

from ridecalc import kernel_cache as _kernel_cache  # noqa: E402 - before any kernel is defined

KERNEL_CACHE_DIR = _kernel_cache.install(__version__)
