"""The smoothed Hamming loss field (thesis 2.2): 0 on the demonstrated path, rising to 1 a few cells away."""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def path_distance(shape: tuple[int, int], path: np.ndarray) -> np.ndarray:
    """(H, W) float64 exact Euclidean distance of every cell to the nearest cell of ``path`` (K, 2).

    scipy's exact transform, not ``cv2.distanceTransform``: OpenCV's multi-threaded float32 transform differed by
    one ulp (1.9e-6 at 30 cells) between processes, and LEARCH amplified that into different runs of the same
    command (argmin ties of the loss-augmented plans flip).
    """
    mask = np.ones(shape, np.uint8)
    mask[path[:, 0], path[:, 1]] = 0
    return ndimage.distance_transform_edt(mask)


def hamming_loss_field(shape: tuple[int, int], path: np.ndarray, radius: float = 3.0) -> np.ndarray:
    """(H, W) float64 loss ``1 - exp(-d^2 / (2 radius^2))`` with d the distance to the path.

    Args:
        shape: grid shape.
        path: (K, 2) demonstrated cells.
        radius: cells over which the loss rises (about 0.4 at d = radius, 0.99 at d = 3 radius).
    """
    if not radius > 0:
        raise ValueError(f"loss radius must be > 0, got {radius!r}")
    d = path_distance(shape, path).astype(np.float64)
    return 1.0 - np.exp(-(d**2) / (2.0 * radius**2))
