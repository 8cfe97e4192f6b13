"""Height-map features of the 2-D navigation grid (the footstep lattice's xy grid), and the hand-engineered
navigation cost map the learned one is compared with (thesis 6.6.2, Fig. 6.10's "engineered" heuristic).

Every feature is a linear or rank filter of the 1 cm height map read at the grid's cell centres (or its maximum
over the grid cell): Gaussian relief at several scales, slopes, plane-fit roughness, height ranges and a
Laplacian; optionally (``clearance``) the distance to the nearest height jump of 3, 6 and 12 cm, which tells
wall and rock edges from the ground a body can pass (a distance transform of a thresholded height-range map).
None of them knows the footstep planner's costs; MmpBoost's trees (6.6) build the nonlinear cost.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

FEATURE_NAMES = (
    "height",
    "relief_5cm",
    "relief_10cm",
    "relief_20cm",
    "slope_1cm",
    "slope_3cm",
    "slope_6cm",
    "slope_1cm_max_cell",
    "slope_1cm_max_2cells",
    "rough_5cm",
    "rough_10cm",
    "range_5cm",
    "range_10cm",
    "range_20cm",
    "laplacian_3cm",
    "uneven_5cm",
    "uneven_15cm",
)

# jumps (m) of the height map whose distance fields are the optional clearance features
CLEARANCE_JUMPS = (0.03, 0.06, 0.12)
CLEARANCE_CAP = 0.4  # m: distances beyond this read as this
CLEARANCE_NAMES = tuple(f"clearance_{round(100 * j)}cm" for j in CLEARANCE_JUMPS)


def feature_names(clearance: bool = False) -> tuple[str, ...]:
    """The names of :func:`map_features`' columns (with the clearance features when ``clearance``)."""
    return FEATURE_NAMES + (CLEARANCE_NAMES if clearance else ())


def _plane_rms(z: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """RMS residual of the least-squares plane over (2k+1)^2 windows, and its gradient norm |b| + |c| (m per cell).

    On a symmetric window the design [1, dx, dy] is orthogonal, so the fit is three separable filters:
    ``a = mean z``, ``b = mean(dx z) / mean(dx^2)``, ``c = mean(dy z) / mean(dy^2)``, and the mean squared residual
    is ``mean z^2 - a mean z - b mean(dx z) - c mean(dy z)``.
    """
    size = 2 * k + 1
    ramp = np.arange(-k, k + 1, dtype=np.float64) / size
    flat = np.full(size, 1.0 / size)
    m2 = float((np.arange(-k, k + 1) ** 2).mean())

    def sep(img: np.ndarray, along_rows: np.ndarray, along_cols: np.ndarray) -> np.ndarray:
        tmp = ndimage.correlate1d(img, along_rows, axis=0, mode="nearest")
        return ndimage.correlate1d(tmp, along_cols, axis=1, mode="nearest")

    mean = sep(z, flat, flat)
    mx = sep(z, flat, ramp)  # mean(dx z), dx along columns
    my = sep(z, ramp, flat)
    b, c = mx / m2, my / m2
    rms = np.sqrt(np.maximum(sep(z * z, flat, flat) - mean * mean - b * mx - c * my, 0.0))
    return rms, np.abs(b) + np.abs(c)


def _at_cells(m: np.ndarray, cell_size: float, cell: float, shape: tuple[int, int]) -> np.ndarray:
    """(ny, nx) values of a fine map at the grid's cell centres ``(c, r) * cell`` (nearest fine cell)."""
    ny, nx = shape
    rows = np.clip(np.rint(np.arange(ny) * cell / cell_size).astype(np.int64), 0, m.shape[0] - 1)
    cols = np.clip(np.rint(np.arange(nx) * cell / cell_size).astype(np.int64), 0, m.shape[1] - 1)
    return m[np.ix_(rows, cols)]


def clearance_maps(heights: np.ndarray, cell_size: float) -> list[np.ndarray]:
    """(H, W) distance (m, capped at ``CLEARANCE_CAP``) from each cell to the nearest cell whose height range
    over a 3 cm window exceeds each of ``CLEARANCE_JUMPS`` (a step edge or a wall's side)."""
    z = np.asarray(heights, dtype=np.float64)
    n = max(2, int(round(0.03 / cell_size)))
    rng = ndimage.maximum_filter(z, n, mode="nearest") - ndimage.minimum_filter(z, n, mode="nearest")
    out = []
    for jump in CLEARANCE_JUMPS:
        edge = rng > jump
        if edge.any():
            d = ndimage.distance_transform_edt(~edge) * cell_size
        else:
            d = np.full(z.shape, CLEARANCE_CAP)
        out.append(np.minimum(d, CLEARANCE_CAP))
    return out


def map_features(
    heights: np.ndarray, cell_size: float, cell: float, shape: tuple[int, int], *, clearance: bool = False
) -> np.ndarray:
    """(ny * nx, len(feature_names(clearance))) float32 features of the 2-D grid, rows in row-major cell order.

    Args:
        heights: (H, W) heights (m) at ``cell_size`` (m per cell).
        cell: metres per grid cell (the 2-D planner's cell).
        shape: (ny, nx) of the grid.
        clearance: append the distance-to-height-jump features (``CLEARANCE_NAMES``).
    """
    z = np.asarray(heights, dtype=np.float64)
    px = 1.0 / cell_size  # cells per metre

    def cells(m: np.ndarray) -> np.ndarray:
        return _at_cells(m, cell_size, cell, shape)

    def gauss(sigma_m: float) -> np.ndarray:
        return ndimage.gaussian_filter(z, sigma_m * px, mode="nearest")

    def slope(sigma_m: float) -> np.ndarray:
        gy, gx = np.gradient(gauss(sigma_m), cell_size)
        return np.hypot(gx, gy)

    def rng(side_m: float) -> np.ndarray:
        n = max(2, int(round(side_m * px)))
        return ndimage.maximum_filter(z, n, mode="nearest") - ndimage.minimum_filter(z, n, mode="nearest")

    fine = gauss(0.01)
    s1 = slope(0.01)
    cell_px = max(1, int(round(cell * px)))
    rough5, grad5 = _plane_rms(z, max(1, int(round(0.025 * px))))
    rough10, _ = _plane_rms(z, max(1, int(round(0.05 * px))))
    _, grad15 = _plane_rms(z, max(1, int(round(0.075 * px))))
    # a plane with gradient |b| + |c| (m per cell) spans (|b| + |c|) (n - 1) over a square of n cells
    uneven5 = np.maximum(rng(0.05) - grad5 * (max(2, round(0.05 * px)) - 1), 0.0)
    uneven15 = np.maximum(rng(0.15) - grad15 * (max(2, round(0.15 * px)) - 1), 0.0)
    chans = [
        fine - np.median(z),
        fine - gauss(0.05),
        fine - gauss(0.10),
        fine - gauss(0.20),
        s1,
        slope(0.03),
        slope(0.06),
        ndimage.maximum_filter(s1, cell_px, mode="nearest"),
        ndimage.maximum_filter(s1, 2 * cell_px, mode="nearest"),
        rough5,
        rough10,
        rng(0.05),
        rng(0.10),
        rng(0.20),
        ndimage.gaussian_laplace(z, 0.03 * px, mode="nearest") * px * px,
        uneven5,
        uneven15,
    ]
    if clearance:
        chans += clearance_maps(z, cell_size)
    return np.stack([cells(c).reshape(-1) for c in chans], axis=1).astype(np.float32)


def engineered_costs(
    heights: np.ndarray, cell_size: float, cell: float, shape: tuple[int, int]
) -> np.ndarray:
    """(ny, nx) float64 hand-engineered navigation costs from slope and roughness thresholds.

    ``1 + 2 slope`` (slope of the 3 cm smoothed heights), plus 4 where the slope exceeds 0.35, plus 4 where the
    RMS roughness of the 5 cm plane fit exceeds 5 mm, plus 4 where the height range within 10 cm exceeds 5 cm:
    the kind of map a person tunes by hand for a 2-D navigation planner.
    """
    z = np.asarray(heights, dtype=np.float64)
    px = 1.0 / cell_size
    gy, gx = np.gradient(ndimage.gaussian_filter(z, 0.03 * px, mode="nearest"), cell_size)
    slope = np.hypot(gx, gy)
    rough, _ = _plane_rms(z, max(1, int(round(0.025 * px))))
    n = max(2, int(round(0.10 * px)))
    rng = ndimage.maximum_filter(z, n, mode="nearest") - ndimage.minimum_filter(z, n, mode="nearest")
    cost = 1 + 2 * slope + 4 * (slope > 0.35) + 4 * (rough > 0.005) + 4 * (rng > 0.05)
    return _at_cells(cost, cell_size, cell, shape).astype(np.float64)
