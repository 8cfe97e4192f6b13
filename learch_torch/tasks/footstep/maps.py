"""Per-cell terrain maps of a height map and bilinear sampling of them at continuous map-frame points.

Thesis 6.5.1 builds terrain features from "a series of Gaussian convolutions of the height map" and "the
parameters of two locally quadratic regression approximations to the terrain built at two different
resolutions". Both are linear filters of the heights, computed once per board here (scipy), stacked as channels
and sampled at every candidate of every decision in one ``grid_sample`` call on the configured device.

The local quadratic fit at a cell minimises ``sum_u w(u) (z(p + u) - q(u))^2`` over
``q(u) = a + b u_x + c u_y + d u_x^2 + e u_x u_y + f u_y^2`` (u in metres, x along columns, y along rows) with
Gaussian weights w over a square window; its six parameters are each one correlation kernel, the rows of
``(X^T W X)^-1 X^T W``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage


def quadratic_kernels(radius: int, cell_size: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Correlation kernels of the weighted local quadratic fit over a (2r+1)^2 window.

    Args:
        radius: window half-width r in cells; weights are Gaussian with sigma r / 2.
        cell_size: metres per cell (the parameters are per metre).

    Returns:
        (kernels (6, 2r+1, 2r+1) for a, b, c, d, e, f; the design X (K, 6); the normalised weights w (K,)).
    """
    off = np.arange(-radius, radius + 1)
    dy, dx = np.meshgrid(off, off, indexing="ij")  # rows, columns
    ux, uy = dx.ravel() * cell_size, dy.ravel() * cell_size
    design = np.column_stack([np.ones_like(ux), ux, uy, ux * ux, ux * uy, uy * uy])
    w = np.exp(-(dx.ravel() ** 2 + dy.ravel() ** 2) / (2 * (radius / 2) ** 2))
    w /= w.sum()
    solve = np.linalg.solve(design.T @ (w[:, None] * design), design.T * w)  # (6, K)
    return solve.reshape(6, 2 * radius + 1, 2 * radius + 1), design, w


def quadratic_fit(heights: np.ndarray, radius: int, cell_size: float) -> tuple[np.ndarray, np.ndarray]:
    """Parameters (6, H, W) of the local quadratic fit at every cell and its weighted RMS residual (H, W).

    Borders replicate the edge heights (``mode="nearest"``).
    """
    z = heights.astype(np.float64)
    kernels, design, w = quadratic_kernels(radius, cell_size)
    params = np.stack([ndimage.correlate(z, k, mode="nearest") for k in kernels])
    size = 2 * radius + 1
    # sum w (z - X beta)^2 = sum w z^2 - beta . (X^T W z), because beta solves the normal equations
    mean_sq = ndimage.correlate(z * z, w.reshape(size, size), mode="nearest")
    xtwz = np.stack(
        [ndimage.correlate(z, (design[:, j] * w).reshape(size, size), mode="nearest") for j in range(6)]
    )
    resid = np.sqrt(np.maximum(mean_sq - (params * xtwz).sum(0), 0.0))
    return params, resid


def feature_maps(
    heights: np.ndarray, cell_size: float, sigmas: Sequence[float], fit_radii: Sequence[float]
) -> np.ndarray:
    """(len(sigmas) + 6 len(fit_radii), H, W) float32 terrain channels of a board.

    Channels: Gaussian smoothings of the heights at ``sigmas`` (m), then per radius (m) the quadratic-fit
    parameters a, b, c, d, e, f in the map frame (the featuriser turns b..f into the body frame).
    """
    z = heights.astype(np.float64)
    chans = [ndimage.gaussian_filter(z, s / cell_size, mode="nearest") for s in sigmas]
    for r in fit_radii:
        params, _ = quadratic_fit(z, max(1, int(round(r / cell_size))), cell_size)
        chans.extend(params)
    return np.stack(chans).astype(np.float32)


EXPERT_CHANNELS = ("height", "slope", "roughness", "concavity", "depth")


def expert_maps(heights: np.ndarray, cell_size: float) -> np.ndarray:
    """(5, H, W) float32 maps the hidden expert cost reads (``EXPERT_CHANNELS``).

    height: smoothed at 1 cm; slope: gradient norm of the 2 cm quadratic fit; roughness: its RMS residual (m);
    concavity: its Laplacian 2 (d + f) (1/m, > 0 in cracks and hollows); depth: how far the 1 cm height lies
    below the 6 cm Gaussian mean of its surroundings (m, > 0 in cracks and gaps).
    """
    z = heights.astype(np.float64)
    fine = ndimage.gaussian_filter(z, 0.01 / cell_size, mode="nearest")
    params, resid = quadratic_fit(z, max(1, int(round(0.02 / cell_size))), cell_size)
    slope = np.hypot(params[1], params[2])
    concavity = 2 * (params[3] + params[5])
    depth = ndimage.gaussian_filter(z, 0.06 / cell_size, mode="nearest") - fine
    return np.stack([fine, slope, resid, concavity, depth]).astype(np.float32)


def sample(maps: torch.Tensor, points: torch.Tensor, cell_size: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Bilinear samples of map channels at map-frame points.

    Args:
        maps: (C, H, W) channels of one board.
        points: (..., 2) map-frame points (x along columns, y along rows, metres from cell (0, 0)).
        cell_size: metres per cell.

    Returns:
        ((..., C) samples in ``maps``' dtype, with edge values beyond the border; (...) bool: point on the map).
    """
    c, h, w = maps.shape
    flat = points.reshape(-1, 2).to(maps.dtype)
    col, row = flat[:, 0] / cell_size, flat[:, 1] / cell_size
    grid = torch.stack([2 * col / max(w - 1, 1) - 1, 2 * row / max(h - 1, 1) - 1], -1)
    out = F.grid_sample(
        maps[None], grid[None, None], mode="bilinear", padding_mode="border", align_corners=True
    )
    on = (col >= 0) & (col <= w - 1) & (row >= 0) & (row <= h - 1)
    return out[0, :, 0].T.reshape(*points.shape[:-1], c), on.reshape(points.shape[:-1])
