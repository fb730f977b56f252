"""The named colour palette of the synthetic objects and tables."""

from __future__ import annotations

# name -> linear RGB in [0, 1]. Names are the words the expressions use.
COLOURS: dict[str, tuple[float, float, float]] = {
    'red': (0.82, 0.08, 0.08),
    'green': (0.10, 0.62, 0.18),
    'blue': (0.10, 0.25, 0.85),
    'yellow': (0.95, 0.85, 0.10),
    'orange': (1.00, 0.48, 0.05),
    'purple': (0.50, 0.15, 0.70),
    'white': (0.93, 0.93, 0.93),
    'black': (0.07, 0.07, 0.07),
    'pink': (1.00, 0.50, 0.72),
    'brown': (0.45, 0.27, 0.11),
}

# Table tops, kept away from the object colours.
TABLE_COLOURS: tuple[tuple[float, float, float], ...] = (
    (0.74, 0.64, 0.50),
    (0.66, 0.67, 0.70),
    (0.58, 0.62, 0.66),
    (0.80, 0.74, 0.62),
)

# Background floor seen past the table edge at steep tilts.
FLOOR_COLOUR = (0.30, 0.30, 0.32)
