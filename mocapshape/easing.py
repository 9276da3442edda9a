"""Easing: the one smoothstep every fade, ramp and transition uses.

``smoothstep(x) = 3 x^2 - 2 x^3`` on x clipped to [0, 1], computed as ``x * x * (3 - 2 * x)``: 0 at 0, 1 at 1,
with zero slope at both ends, so a weight that follows it is continuous with its first derivative.

Public names: smoothstep.
"""

import numpy as np


def smoothstep(x: np.ndarray | float) -> np.ndarray:
    """``3 x^2 - 2 x^3`` of ``x`` clipped to [0, 1] (elementwise; NaN stays NaN)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)
