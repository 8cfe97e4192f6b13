"""Cost-map colouring shared by the tasks' pictures (navigation, pedestrian).

A positive cost map is drawn log-scaled on the inferno colour scale, dark = cheap and bright = dear, between the
1st and 99th percentiles of its finite log costs; non-finite cells take the ends of the scale (NaN the cheap end).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["cost_colours", "costmap_image", "log_range"]


def log_range(logc: np.ndarray) -> tuple[float, float]:
    """(lo, hi) of the colour scale: the 1st and 99th percentiles of the finite entries of ``logc`` (any shape);
    (0, 1) when none is finite."""
    finite = logc[np.isfinite(logc)]
    if not finite.size:
        return 0.0, 1.0
    lo, hi = np.percentile(finite, [1, 99])
    return float(lo), float(max(hi, lo + 1e-9))


def cost_colours(logc: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """(..., 3) uint8 RGB inferno colours of (...,) log costs scaled from [lo, hi] to [0, 1] (clipped)."""
    scaled = np.clip((np.nan_to_num(logc, nan=lo, posinf=hi, neginf=lo) - lo) / (hi - lo), 0, 1)
    bgr = cv2.applyColorMap((255 * scaled).astype(np.uint8), cv2.COLORMAP_INFERNO)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def costmap_image(costs: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of a positive cost map, log-scaled (dark = cheap, bright = dear), one pixel
    per cell, without annotations."""
    logc = np.log(np.maximum(np.asarray(costs, np.float64), 1e-12))
    return cost_colours(logc, *log_range(logc))
