"""Which speeds an analysis covered, and whether that is the car's whole speed range.

A verdict ("no porpoising", "no onset") holds only over the speeds that were analysed. Each
command says what it analysed; where that stops short of the speed the verdict needs (the top
speed; for the sweep's rule, the top speed plus its margin) it says so, and the sweep counts no
point as clear of porpoising beyond what its analyses reached.
"""

from __future__ import annotations


REACH_TOLERANCE_KPH = 0.5  # a run's last output sample may fall a step of a ramp short of its end


def analysed(lo_kph: float, hi_kph: float, what: str = "") -> str:
    """The note every verdict carries: ``analysed 0-290 kph`` (``what``: by which analysis)."""
    return f"analysed {lo_kph:.0f}-{hi_kph:.0f} kph" + (f" ({what})" if what else "")


def short_of(reached_kph: float, need_kph: float, what: str, fix: str) -> str | None:
    """A warning when ``reached_kph`` stops below ``need_kph`` (None when it does not)."""
    if reached_kph >= need_kph - REACH_TOLERANCE_KPH:
        return None
    return (f"{what} reaches {reached_kph:.0f} kph, below the {need_kph:.0f} kph its verdict needs: it says "
            f"nothing about {reached_kph:.0f}-{need_kph:.0f} kph ({fix})")
