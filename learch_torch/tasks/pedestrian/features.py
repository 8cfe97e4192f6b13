"""State features of a floor plan (thesis 9.5.3): Gaussian smoothings of the obstacle map at several scales
(and their complements, so a positive linear model can also make open space dear), object presence, constant.

All features lie in [0, 1], so a positive weight vector gives positive costs (the linear Gibbs / IOHC models
keep their weights positive by the exponentiated gradient of Algorithm 15).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import ndimage

DEFAULT_SIGMAS = (1.0, 2.0, 4.0, 8.0)


def feature_names(sigmas: Sequence[float] = DEFAULT_SIGMAS) -> list[str]:
    return (
        [f"obstacle_smooth_{s:g}" for s in sigmas]
        + [f"open_smooth_{s:g}" for s in sigmas]
        + ["object_presence", "constant"]
    )


def state_features(free: np.ndarray, sigmas: Sequence[float] = DEFAULT_SIGMAS) -> np.ndarray:
    """(H, W, d) float64 state features of a floor plan, d = 2 len(sigmas) + 2.

    Args:
        free: (H, W) bool walkable cells (outside the map counts as obstacle).
        sigmas: Gaussian smoothing scales in cells.
    """
    obstacle = (~free).astype(np.float64)
    out = []
    for s in sigmas:
        out.append(ndimage.gaussian_filter(obstacle, float(s), mode="constant", cval=1.0))
    out += [1.0 - f for f in out]
    presence = ndimage.binary_dilation(~free, np.ones((3, 3), bool), border_value=1).astype(np.float64)
    out += [presence, np.ones_like(obstacle)]
    return np.clip(np.stack(out, axis=-1), 0.0, 1.0)
