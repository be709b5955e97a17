"""Numbers in words that decide: a figure shown beside the threshold it is judged against is
printed to the precision that shows which side of it it lies (299.9 kph against 300 needed, never
"300 kph ... 300 needed")."""

from __future__ import annotations

import math


def sides(value: float, threshold: float, decimals: int = 0, most: int = 6) -> str:
    """``value`` with at least ``decimals`` decimals and as many more (up to ``most``) as it takes
    for the printed number to lie on the same side of ``threshold`` as the value itself."""
    if not (math.isfinite(value) and math.isfinite(threshold)):
        return f"{value:.{decimals}f}"
    for d in range(decimals, most + 1):
        shown = round(value, d)
        if (shown < threshold) == (value < threshold) and (shown > threshold) == (value > threshold):
            return f"{value:.{d}f}"
    return f"{value:.{most}f}"
