"""The elements of the arm task: workspace voxels, their per-problem cost fields and the body points' occupancy.

A :class:`CostGrid` is an axis-aligned box of cubic voxels over the arm's workspace; its M = X Y Z voxel
centres are the task's elements. A cost per voxel is read at any workspace point by trilinear interpolation
between voxel centres, exactly like the obstacle distance field (points outside the grid take the value at the
nearest grid point). :class:`VoxelCostField` holds one such field per problem of a CHOMP batch and is what
CHOMP's optional extra workspace potential (:class:`learch_torch.chomp.objective.WorkspaceCost`) is called with.

The learned-cost functional of a trajectory is CHOMP's arc-length-weighted discretisation (10.2.6)::

    F(xi) = w sum_t sum_u 1/2 (c(x_u(q_{t+1})) + c(x_u(q_t))) ||x_u(q_{t+1}) - x_u(q_t)||,
    c(x) = sum_v phi_v(x) C_v                                  (trilinear weights phi_v)

so it is linear in the voxel costs C and its gradient, the *visitation* of the trajectory, is
``mu_v = w sum_{t,u} a_{t,u} phi_v(x_u(q_t))`` with ``a_{t,u} = 1/2 (s_{t-1,u} + s_{t,u})`` the arc length
around waypoint t (:func:`occupancy`); ``F = mu . C`` exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from learch_torch.planning.elements import Visitation

__all__ = ["CostGrid", "VoxelCostField", "trilinear", "occupancy", "arc_weights"]


@dataclass(frozen=True)
class CostGrid:
    """Voxels of edge ``voxel`` from ``lower`` to at least ``upper``; index order (x, y, z), row-major.

    Attributes:
        lower: minimum corner (m).
        upper: maximum corner (m); the grid holds ``ceil((upper - lower) / voxel)`` voxels per axis.
        voxel: voxel edge (m).
    """

    lower: tuple[float, float, float] = (-0.6, -1.05, -0.45)
    upper: tuple[float, float, float] = (1.2, 1.05, 1.45)
    voxel: float = 0.06

    def __post_init__(self) -> None:
        if len(self.lower) != 3 or len(self.upper) != 3:
            raise ValueError("task.grid lower and upper need 3 coordinates")
        if not (isinstance(self.voxel, (int, float)) and self.voxel > 0):
            raise ValueError(f"task.grid.voxel must be > 0, got {self.voxel!r}")
        object.__setattr__(self, "lower", tuple(float(v) for v in self.lower))
        object.__setattr__(self, "upper", tuple(float(v) for v in self.upper))
        object.__setattr__(self, "voxel", float(self.voxel))
        if any(u - lo < 2 * self.voxel for lo, u in zip(self.lower, self.upper, strict=True)):
            raise ValueError("task.grid needs at least 2 voxels per axis (upper - lower >= 2 voxel)")

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(  # type: ignore[return-value]
            int(np.ceil((u - lo) / self.voxel - 1e-9)) for lo, u in zip(self.lower, self.upper, strict=True)
        )

    @property
    def size(self) -> int:
        """M, the number of voxels."""
        X, Y, Z = self.shape
        return X * Y * Z

    def centers(self) -> np.ndarray:
        """``(M, 3)`` voxel centres (float64), row-major in (x, y, z)."""
        axes = [lo + (np.arange(r) + 0.5) * self.voxel for lo, r in zip(self.lower, self.shape, strict=True)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def trilinear(points: Tensor, grid: CostGrid) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Trilinear interpolation weights of points between voxel centres (clamped to the grid).

    Args:
        points: ``(3, ...)`` world coordinates.
        grid: the voxel grid.

    Returns:
        ``(index, weight, dweight, inside)``: ``(8, ...)`` int64 flat voxel index of each cell corner
        (corner ``4a + 2b + c``), ``(8, ...)`` weights (summing to 1; differentiable by autograd in the points),
        ``(3, 8, ...)`` the weights' derivatives along x, y, z (per metre), and ``(3, ...)`` whether each
        coordinate lies inside the grid's span of centres (outside, the field is constant along it).
    """
    dims = grid.shape
    kw: dict[str, Any] = {"dtype": points.dtype, "device": points.device}
    lower = torch.tensor(grid.lower, **kw).view(3, *([1] * (points.ndim - 1)))
    top = torch.tensor([d - 1 for d in dims], **kw).view_as(lower)
    u = (points - lower) / grid.voxel - 0.5  # continuous index, centres at integers
    uc = torch.minimum(torch.maximum(u, torch.zeros_like(u)), top)
    inside = u == uc
    i0 = torch.minimum(uc.detach().floor(), top - 1)
    f = uc - i0  # (3, ...) fractions
    i = i0.to(torch.int64)
    X, Y, Z = dims
    idx, w, dw = [], [], []
    for a in (0, 1):
        for b in (0, 1):
            for c in (0, 1):
                wx = f[0] if a else 1 - f[0]
                wy = f[1] if b else 1 - f[1]
                wz = f[2] if c else 1 - f[2]
                sx, sy, sz = (1.0 if a else -1.0), (1.0 if b else -1.0), (1.0 if c else -1.0)
                idx.append(((i[0] + a) * Y + (i[1] + b)) * Z + (i[2] + c))
                w.append(wx * wy * wz)
                dw.append(torch.stack([sx * wy * wz, sy * wx * wz, sz * wx * wy]).detach())
    dweight = torch.stack(dw, 1) / grid.voxel * inside.unsqueeze(1).to(points.dtype)
    return torch.stack(idx), torch.stack(w), dweight, inside


class VoxelCostField:
    """K cost fields on one :class:`CostGrid`, CHOMP's extra workspace potential (``WorkspaceCost``).

    Args:
        values: ``(K, M)`` cost per voxel of each field (one per problem of the batch).
        grid: the voxel grid.
        weight: multiplier w of the functional (the learned term's weight in CHOMP's objective).
    """

    def __init__(self, values: Tensor, grid: CostGrid, weight: float = 1.0):
        if values.ndim != 2 or values.shape[1] != grid.size:
            raise ValueError(f"values must be (K, {grid.size}), got {tuple(values.shape)}")
        self.values = values.reshape(-1)
        self.grid, self.weight, self.size = grid, float(weight), grid.size

    def __call__(self, points: Tensor, rows: Tensor) -> tuple[Tensor, Tensor]:
        """``points (3, N, T, P)``, ``rows (N,)`` -> ``(w c (N, T, P), w grad c (3, N, T, P))``."""
        idx, w, dw, _ = trilinear(points, self.grid)
        vals = self.values.to(points.dtype)
        offset = (rows.to(torch.int64) * self.size).view(1, -1, *([1] * (points.ndim - 2)))
        v = vals[idx + offset]  # (8, N, T, P)
        c = (w * v).sum(0)
        grad = (dw * v.unsqueeze(0)).sum(1)
        return self.weight * c, self.weight * grad


def arc_weights(points: Tensor) -> Tensor:
    """``(3, ..., T, P) -> (..., T, P)``: ``a_t = 1/2 (s_{t-1} + s_t)``, s the body points' segment lengths."""
    seg = torch.linalg.vector_norm(points[..., 1:, :] - points[..., :-1, :], dim=0)  # (..., T-1, P)
    pad = torch.zeros_like(seg[..., :1, :])
    return 0.5 * (torch.cat([pad, seg], -2) + torch.cat([seg, pad], -2))


def occupancy(points: Tensor, grid: CostGrid, weight: float = 1.0) -> list[Visitation]:
    """Visitations of trajectories' body points: the gradient of the learned-cost functional w.r.t. the voxels.

    Args:
        points: ``(3, B, T, P)`` body points along B whole trajectories (ends included).
        grid: the voxel grid.
        weight: the functional's weight w.

    Returns:
        B :class:`Visitation` objects over the grid's M voxels (float64 weights, no duplicates).
    """
    p = points.detach().to(torch.float64)
    idx, w, _, _ = trilinear(p, grid)  # (8, B, T, P)
    a = arc_weights(p)  # (B, T, P)
    vals = (w * a.unsqueeze(0) * weight).movedim(1, 0).reshape(p.shape[1], -1).cpu().numpy()
    inds = idx.movedim(1, 0).reshape(p.shape[1], -1).cpu().numpy()
    out = []
    for b in range(p.shape[1]):
        keep = vals[b] > 0
        uniq, inv = np.unique(inds[b][keep], return_inverse=True)
        out.append(Visitation(uniq, np.bincount(inv, weights=vals[b][keep], minlength=len(uniq))))
    return out


def stack_costs(costs: Sequence[np.ndarray], like: Tensor) -> Tensor:
    """``(K, M)`` tensor of per-problem voxel costs in the dtype and device of ``like``."""
    return torch.as_tensor(np.stack([np.asarray(c, dtype=np.float64) for c in costs]), dtype=like.dtype).to(
        like.device
    )
