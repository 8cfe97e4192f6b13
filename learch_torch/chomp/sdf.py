"""Voxel grid, signed distance field by Euclidean distance transform, and trilinear lookup in torch (10.2.4).

The field is computed as the thesis describes: a boolean voxel map of the obstacles, the Euclidean distance
transform (``scipy.ndimage.distance_transform_edt``) of its complement and of itself, and their difference.
Lookups interpolate trilinearly between voxel centres and return the value with its analytic gradient; the
value is also differentiable by autograd. Points outside the grid take the value at the nearest grid point
plus their distance to it (the grid is meant to hold every obstacle).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from scipy import ndimage
from torch import Tensor, nn

from learch_torch.chomp.scene import Scene

__all__ = ["VoxelGrid", "SignedDistanceField", "signed_distance_grid", "occupancy_grid"]


@dataclass(frozen=True)
class VoxelGrid:
    """An axis-aligned grid of cubic voxels.

    Attributes:
        lower: minimum corner (m).
        size: edge length of the (cubic) domain (m), > 0.
        resolution: voxels per edge (50 in the thesis), >= 2.
    """

    lower: tuple[float, float, float] = (-0.7, -1.1, -0.8)
    size: float = 2.2
    resolution: int = 50

    def __post_init__(self) -> None:
        if len(self.lower) != 3:
            raise ValueError("lower needs 3 coordinates")
        if not np.isfinite(self.size) or self.size <= 0:
            raise ValueError(f"grid size must be positive, got {self.size}")
        if int(self.resolution) != self.resolution or self.resolution < 2:
            raise ValueError(f"resolution must be an integer >= 2, got {self.resolution}")
        object.__setattr__(self, "lower", tuple(float(v) for v in self.lower))
        object.__setattr__(self, "resolution", int(self.resolution))

    @property
    def voxel(self) -> float:
        """Voxel edge length h (m)."""
        return self.size / self.resolution

    @property
    def upper(self) -> tuple[float, float, float]:
        """Maximum corner (m)."""
        return tuple(v + self.size for v in self.lower)

    @classmethod
    def fit(
        cls,
        scene: Scene,
        voxel: float = 0.044,
        within: tuple[Sequence[float], Sequence[float]] | None = None,
        pad: float = 0.0,
    ) -> VoxelGrid:
        """The smallest cubic grid of voxel edge ``voxel`` (or finer) that holds every box.

        Args:
            scene: the boxes.
            voxel: largest voxel edge (m).
            within: optional ``(lower, upper)`` corners of the region that matters (the robot's reach): boxes
                are only held as far as they reach into it, so a large floor does not blow the grid up.
            pad: margin (m) added around the boxes' extent.

        Returns:
            A grid whose domain contains the boxes (clipped to ``within``) plus ``pad``.
        """
        if not voxel > 0:
            raise ValueError(f"voxel must be positive, got {voxel}")
        corners = np.asarray([c for b in scene.boxes for c in b.corners()])
        lo, hi = corners.min(0) - pad, corners.max(0) + pad
        if within is not None:
            wlo, whi = np.asarray(within[0], float), np.asarray(within[1], float)
            lo, hi = np.maximum(lo, wlo), np.minimum(hi, whi)
            if np.any(hi <= lo):
                raise ValueError("no box comes within the region the grid must cover")
        size = float((hi - lo).max())
        resolution = max(2, int(np.ceil(size / voxel)))
        center = (lo + hi) / 2
        return cls(tuple(center - size / 2), size, resolution)

    def contains_box(self, box, tolerance: float = 1e-9) -> bool:
        """Whether the box lies entirely inside the grid's domain."""
        c = np.asarray(box.corners())
        return bool(
            (c >= np.asarray(self.lower) - tolerance).all()
            and (c <= np.asarray(self.upper) + tolerance).all()
        )

    def centers(self) -> np.ndarray:
        """Voxel centres ``(R, R, R, 3)`` (float64), index order (x, y, z)."""
        r = self.resolution
        axes = [lo + (np.arange(r) + 0.5) * self.voxel for lo in self.lower]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def occupancy_grid(scene: Scene, grid: VoxelGrid, clip: bool = False) -> np.ndarray:
    """Boolean voxel map: a voxel is occupied when its centre lies within h/2 of a box (so no board is missed).

    Each box is rasterised over the voxels of its bounding box only.

    Args:
        scene: the boxes.
        grid: the voxel grid.
        clip: keep only the part of each box inside the grid; otherwise a box reaching outside the grid is an
            error (the field would not know it there).

    Returns:
        ``(R, R, R)`` bool array, index order (x, y, z).

    Raises:
        ValueError: a box reaches outside the grid and ``clip`` is False.
    """
    if not clip:
        outside = [b.name for b in scene.boxes if not grid.contains_box(b)]
        if outside:
            raise ValueError(
                f"boxes {outside} reach outside the distance-field grid {grid.lower} + {grid.size} m; "
                "enlarge the grid, or let the planner fit one to the scene (grid: null)"
            )
    r, h = grid.resolution, grid.voxel
    lower = np.asarray(grid.lower)
    occ = np.zeros((r, r, r), dtype=bool)
    for box in scene.boxes:
        corners = np.asarray(box.corners())
        lo = np.floor((corners.min(0) - h / 2 - lower) / h - 0.5).astype(int)
        hi = np.ceil((corners.max(0) + h / 2 - lower) / h - 0.5).astype(int) + 1
        lo, hi = np.clip(lo, 0, r), np.clip(hi, 0, r)
        if np.any(hi <= lo):
            continue
        axes = [lower[k] + (np.arange(lo[k], hi[k]) + 0.5) * h for k in range(3)]
        c = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        d = Scene((box,)).signed_distance(torch.from_numpy(c)).numpy()
        occ[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] |= d <= h / 2
    return occ


def signed_distance_grid(occupied: np.ndarray, voxel: float) -> np.ndarray:
    """Signed distance at voxel centres from a boolean map, by two Euclidean distance transforms.

    Outside: distance to the nearest occupied centre minus h/2; inside: minus (distance to the nearest free
    centre minus h/2), so the zero crossing lies half way between an occupied and a free centre.

    Args:
        occupied: ``(X, Y, Z)`` bool array.
        voxel: voxel edge h (m).

    Returns:
        ``(X, Y, Z)`` float64 signed distances (m).
    """
    occupied = np.asarray(occupied, dtype=bool)
    if occupied.ndim != 3:
        raise ValueError(f"occupancy must be 3-D, got shape {occupied.shape}")
    if not occupied.any():
        raise ValueError("occupancy has no occupied voxel: no obstacle lies inside the grid")
    outside = ndimage.distance_transform_edt(~occupied)
    if occupied.all():
        inside = np.full(occupied.shape, np.inf)
    else:
        inside = ndimage.distance_transform_edt(occupied)
    return np.where(occupied, -(inside - 0.5), outside - 0.5) * voxel


class SignedDistanceField(nn.Module):
    """A signed distance field on a voxel grid with differentiable trilinear lookup.

    Lookups return the trilinear interpolant between voxel centres and its exact (analytic) gradient; the
    value is also differentiable by autograd. For speed the 8 corner values of every cell are stored side by
    side, so a lookup gathers one row per point.

    Args:
        values: ``(X, Y, Z)`` signed distances at voxel centres (m).
        lower: minimum corner of the grid (m).
        voxel: voxel edge h (m).

    Attributes:
        build_seconds: time :meth:`from_scene` took to voxelise the scene and transform it (None otherwise).
    """

    def __init__(self, values: Tensor | np.ndarray, lower: Sequence[float], voxel: float):
        super().__init__()
        values = torch.as_tensor(values, dtype=torch.float64)
        if values.ndim != 3 or min(values.shape) < 2:
            raise ValueError(
                f"values must be a 3-D grid with at least 2 voxels per axis, got {tuple(values.shape)}"
            )
        if not voxel > 0:
            raise ValueError(f"voxel must be positive, got {voxel}")
        X, Y, Z = values.shape
        corners = [
            values[a : a + X - 1, b : b + Y - 1, c : c + Z - 1]
            for a in (0, 1)
            for b in (0, 1)
            for c in (0, 1)
        ]
        self.register_buffer("values", values)
        # (8, cells): corner 4a + 2b + c of every cell, so that a lookup gathers one column per point
        self.register_buffer("corners", torch.stack(corners).reshape(8, -1))
        self.register_buffer("lower", torch.tensor([float(v) for v in lower], dtype=torch.float64))
        self.voxel = float(voxel)
        self.build_seconds: float | None = None
        self._cache: dict = {}

    @classmethod
    def from_scene(
        cls, scene: Scene, grid: VoxelGrid | None = None, clip: bool = False
    ) -> SignedDistanceField:
        """Voxelise a scene and compute its field (10.2.4); the time taken goes to ``build_seconds``.

        Args:
            scene: the boxes (and meshes, see :class:`learch_torch.chomp.scene.Scene`).
            grid: the voxel grid (default :class:`VoxelGrid`'s).
            clip: see :func:`occupancy_grid` (default: a box outside the grid is an error).
        """
        grid = VoxelGrid() if grid is None else grid
        t0 = time.perf_counter()
        occ = occupancy_grid(scene, grid, clip=clip)
        values = signed_distance_grid(occ, grid.voxel)
        field = cls(values, grid.lower, grid.voxel)
        field.build_seconds = time.perf_counter() - t0
        return field

    def _exact_cells(self, dtype: torch.dtype) -> bool:
        cells = self.corners.shape[1]
        return cells < (2**24 if dtype == torch.float32 else 2**53) and dtype in (
            torch.float32,
            torch.float64,
        )

    def _tables(self, like: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        key = (like.dtype, like.device)
        if key not in self._cache:
            kw = {"dtype": like.dtype, "device": like.device}
            X, Y, Z = self.values.shape
            self._cache = {
                key: (
                    self.corners.to(**kw),
                    self.lower.to(**kw).view(3, 1),
                    torch.tensor([X - 1, Y - 1, Z - 1], **kw).view(3, 1),  # largest voxel index per axis
                    torch.tensor([[(Y - 1) * (Z - 1), Z - 1, 1]], **kw),  # cell strides
                )
            }
        return self._cache[key]

    def sample(self, points: Tensor, need_grad: bool = True) -> tuple[Tensor, Tensor | None]:
        """Distance and gradient at points given coordinates first.

        Points outside the grid take the value at the nearest grid point plus their distance to it, with the
        gradient pointing away from the grid.

        Args:
            points: ``(3, ...)`` world coordinates.
            need_grad: also compute the gradient (False: ``grad`` is None, for collision tests).

        Returns:
            ``(d, grad)`` of shapes ``(...)`` and ``(3, ...)``.
        """
        table, lower, top, strides = self._tables(points)
        shape = points.shape[1:]
        p = points.reshape(3, -1)
        u = (p - lower) * (1.0 / self.voxel) - 0.5  # continuous voxel index, centres at integers
        uc = torch.clamp(u, min=torch.zeros_like(top), max=top)
        i0 = torch.minimum(uc.detach().floor(), top - 1)
        fx, fy, fz = uc - i0  # fractions in [0, 1]
        if self._exact_cells(points.dtype):
            cell = (strides @ i0).squeeze(0).to(torch.int64)  # flat cell index (exact in this dtype)
        else:
            i = i0.to(torch.int64)
            cell = (i[0] * (self.values.shape[1] - 1) + i[1]) * (self.values.shape[2] - 1) + i[2]
        v = table.index_select(1, cell)  # (8, N) corner values, index 4a + 2b + c
        lo, hi = v[:4], v[4:]  # x = 0 and x = 1 faces, over (b, c)
        dx = hi - lo
        vx = torch.addcmul(lo, fx, dx)  # (4, N) interpolated along x
        dy = vx[2:] - vx[:2]
        vxy = torch.addcmul(vx[:2], fy, dy)  # (2, N) along x and y
        gz = vxy[1] - vxy[0]
        d = torch.addcmul(vxy[0], fz, gz)
        excess = (u - uc) * self.voxel
        e2 = (excess * excess).sum(0)
        outside = e2 > 0
        if not need_grad:  # distances only (collision tests)
            if bool(outside.any()):
                d = d + torch.sqrt(e2)
            return d.reshape(shape), None
        gy = torch.addcmul(dy[0], fz, dy[1] - dy[0])
        dxy = torch.addcmul(dx[:2], fy, dx[2:] - dx[:2])
        gx = torch.addcmul(dxy[0], fz, dxy[1] - dxy[0])
        grad = torch.stack([gx, gy, gz]) * (1.0 / self.voxel)
        # outside the grid: add the distance to the grid and point away from it
        if bool(outside.any()):
            far = torch.where(
                outside, torch.sqrt(torch.where(outside, e2, torch.ones_like(e2))), torch.zeros_like(e2)
            )
            d = d + far
            grad = grad * (u == uc).to(grad.dtype) + excess / far.clamp(min=1e-12)
        return d.reshape(shape), grad.reshape(3, *shape)

    def forward(self, points: Tensor) -> tuple[Tensor, Tensor]:
        """Signed distance and its gradient at points.

        Args:
            points: ``(..., 3)`` world coordinates.

        Returns:
            ``(d, grad)``: ``(...)`` distances and ``(..., 3)`` gradients, in the points' dtype and device;
            ``d`` is differentiable by autograd.
        """
        if points.shape[-1:] != (3,):
            raise ValueError(f"points need a last dimension of 3, got shape {tuple(points.shape)}")
        if not points.is_floating_point():
            raise ValueError(f"points must be floating point, got {points.dtype}")
        d, grad = self.sample(points.movedim(-1, 0))
        return d, grad.movedim(0, -1)
