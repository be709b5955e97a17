"""ridecalc: trackside ride-height, aero-balance and porpoising tool for ground-effect cars."""

__version__ = "0.1.0"
