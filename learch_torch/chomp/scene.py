"""A world of boxes, with exact signed distances (the oracle for the distance field and the dense check).

A box has a centre, full side lengths and a yaw (a turn about the vertical axis, for an opened door).
World coordinates are those of the robot's base plate, z up, the robot facing +x. This module is geometry only:
reading scenes from plain data and YAML/JSON files (with meshes) is :mod:`learch_torch.chomp.scene_files`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = ["Box", "Scene", "household_scene"]


@dataclass(frozen=True)
class Box:
    """An obstacle box.

    Attributes:
        name: label used in reports and pictures.
        center: centre (m), world coordinates.
        size: full side lengths along the box's own x, y, z axes (m), each > 0.
        yaw: turn of the box about the world z axis (rad).
    """

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if len(self.center) != 3 or len(self.size) != 3:
            raise ValueError(f"box {self.name!r}: center and size need 3 values")
        if not all(math.isfinite(v) for v in (*self.center, *self.size, self.yaw)):
            raise ValueError(f"box {self.name!r}: values must be finite")
        if min(self.size) <= 0:
            raise ValueError(f"box {self.name!r}: sizes must be positive, got {self.size}")
        object.__setattr__(self, "center", tuple(float(v) for v in self.center))
        object.__setattr__(self, "size", tuple(float(v) for v in self.size))
        object.__setattr__(self, "yaw", float(self.yaw))

    def corners(self) -> list[tuple[float, float, float]]:
        """The 8 corners in world coordinates (for drawing)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        out = []
        for dx in (-0.5, 0.5):
            for dy in (-0.5, 0.5):
                for dz in (-0.5, 0.5):
                    x, y, z = dx * self.size[0], dy * self.size[1], dz * self.size[2]
                    out.append(
                        (self.center[0] + c * x - s * y, self.center[1] + s * x + c * y, self.center[2] + z)
                    )
        return out

    def to_dict(self) -> dict:
        """Plain form for JSON."""
        return {"name": self.name, "center": list(self.center), "size": list(self.size), "yaw": self.yaw}


def _box_tensors(boxes: Sequence[Box], like: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    kw = {"dtype": like.dtype, "device": like.device}
    centers = torch.tensor([b.center for b in boxes], **kw)
    halves = torch.tensor([b.size for b in boxes], **kw) / 2
    cos = torch.tensor([math.cos(b.yaw) for b in boxes], **kw)
    sin = torch.tensor([math.sin(b.yaw) for b in boxes], **kw)
    return centers, halves, cos, sin


@dataclass(frozen=True)
class Scene:
    """A set of boxes.

    Attributes:
        boxes: the obstacles.
    """

    boxes: tuple[Box, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "boxes", tuple(self.boxes))
        if not self.boxes:
            raise ValueError("a scene needs at least one box")
        if not all(isinstance(b, Box) for b in self.boxes):
            raise ValueError("scene boxes must be Box instances")

    def signed_distance(self, points: Tensor, chunk: int = 1 << 18) -> Tensor:
        """Exact signed distance from points to the nearest box surface (negative inside a box).

        Args:
            points: ``(..., 3)`` world coordinates.
            chunk: points per block, to bound memory.

        Returns:
            ``(...)`` distances (m), in the points' dtype and device.
        """
        if points.shape[-1:] != (3,):
            raise ValueError(f"points need a last dimension of 3, got shape {tuple(points.shape)}")
        flat = points.reshape(-1, 3)
        centers, halves, cos, sin = _box_tensors(self.boxes, flat)
        out = torch.empty(flat.shape[0], dtype=flat.dtype, device=flat.device)
        for i in range(0, flat.shape[0], chunk):
            p = flat[i : i + chunk, None, :] - centers  # (n, K, 3)
            local = torch.stack(
                [cos * p[..., 0] + sin * p[..., 1], -sin * p[..., 0] + cos * p[..., 1], p[..., 2]], -1
            )
            q = local.abs() - halves
            outside = torch.linalg.vector_norm(q.clamp(min=0), dim=-1)
            inside = q.max(dim=-1).values.clamp(max=0)
            out[i : i + chunk] = (outside + inside).min(dim=1).values
        return out.reshape(points.shape[:-1])

    def segment_distance(self, a: Tensor, b: Tensor, iterations: int = 32, chunk: int = 1 << 15) -> Tensor:
        """Signed distance from segments to the nearest box (capsule clearance is this minus the radius).

        A box's signed distance is a convex function of position, so along a segment it has one minimum, found
        by golden-section search. Only (segment, box) pairs that can hold the minimum are searched: a box whose
        distance at the segment's midpoint, less half the segment's length, exceeds the smallest distance seen
        at the segment's ends and midpoint is skipped (distances are 1-Lipschitz). The result is a lower bound
        of the true minimum, below it by at most ``0.618^iterations`` times the segment's length (1e-7 of it at
        the default): the bracket's width is subtracted, so a check built on it errs on the safe side.

        Args:
            a, b: ``(..., 3)`` segment ends, world coordinates.
            iterations: golden-section steps.
            chunk: segments per block.

        Returns:
            ``(...)`` distances (m), in the inputs' dtype and device.
        """
        if a.shape != b.shape or a.shape[-1:] != (3,):
            raise ValueError(
                f"segment ends need matching shapes (..., 3), got {tuple(a.shape)}, {tuple(b.shape)}"
            )
        fa, fb = a.reshape(-1, 3), b.reshape(-1, 3)
        centers, halves, cos, sin = _box_tensors(self.boxes, fa)
        out = torch.empty(fa.shape[0], dtype=fa.dtype, device=fa.device)
        ratio = (math.sqrt(5.0) - 1.0) / 2.0

        def sdf(p: Tensor, k: Tensor | None = None) -> Tensor:
            """Points ``(n, K, 3)`` against every box, or points ``(P, 3)`` each against box ``k[i]``."""
            c, h, co, si = (
                (centers, halves, cos, sin) if k is None else (centers[k], halves[k], cos[k], sin[k])
            )
            r = p - c
            local = torch.stack(
                [co * r[..., 0] + si * r[..., 1], -si * r[..., 0] + co * r[..., 1], r[..., 2]], -1
            )
            q = local.abs() - h
            return torch.linalg.vector_norm(q.clamp(min=0), dim=-1) + q.max(dim=-1).values.clamp(max=0)

        for i in range(0, fa.shape[0], chunk):
            pa, pb = fa[i : i + chunk], fb[i : i + chunk]
            d = pb - pa
            length = torch.linalg.vector_norm(d, dim=-1)  # (n,)
            at_mid = sdf((pa + 0.5 * d).unsqueeze(1))  # (n, K)
            seen = torch.minimum(torch.minimum(sdf(pa.unsqueeze(1)), sdf(pb.unsqueeze(1))), at_mid).amin(1)
            seg, box = torch.nonzero(at_mid - 0.5 * length.unsqueeze(1) <= seen.unsqueeze(1), as_tuple=True)
            qa, qd = pa[seg], d[seg]  # (P, 3) the pairs that may hold the minimum
            lo = torch.zeros(seg.shape[0], 1, dtype=fa.dtype, device=fa.device)
            hi = torch.ones_like(lo)
            x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
            f1, f2 = sdf(qa + x1 * qd, box), sdf(qa + x2 * qd, box)
            for _ in range(iterations):
                left = (f1 <= f2).unsqueeze(-1)  # the minimum lies in [lo, x2]
                hi = torch.where(left, x2, hi)
                lo = torch.where(left, lo, x1)
                x1n = torch.where(left, hi - ratio * (hi - lo), x2)
                x2n = torch.where(left, x1, lo + ratio * (hi - lo))
                fn = sdf(qa + torch.where(left, x1n, x2n) * qd, box)
                f1, f2 = torch.where(left[:, 0], fn, f2), torch.where(left[:, 0], f1, fn)
                x1, x2 = x1n, x2n
            found = torch.minimum(f1, f2) - (hi - lo)[:, 0] * length[seg]  # a lower bound of the minimum
            best = seen.clone().scatter_reduce(0, seg, found, reduce="amin")
            out[i : i + chunk] = best
        return out.reshape(a.shape[:-1])

    def to_dict(self) -> list[dict]:
        """Plain form for JSON."""
        return [b.to_dict() for b in self.boxes]


def _slab(name: str, lo: Sequence[float], hi: Sequence[float]) -> Box:
    center = tuple((a + b) / 2 for a, b in zip(lo, hi, strict=True))
    size = tuple(b - a for a, b in zip(lo, hi, strict=True))
    return Box(name, center, size)


def household_scene() -> Scene:
    """The household scene of the benchmark (10.3.2): a table, a shelf unit and a wall cupboard with an open door.

    The robot stands on a pedestal whose top (the base plate, z = 0) is level with the table top, 0.75 m above
    the floor. In front of it (+x) is the table; to its left (+y) a shelf unit open towards the robot; to its
    right (-y) a wall cupboard, open towards the robot, with its door swung out. Boards are 3-4 cm thick.
    """
    b = []
    # table: top 4 cm thick at z = 0, four legs to the floor
    b.append(_slab("table top", (0.35, -0.40, -0.04), (1.00, 0.35, 0.0)))
    for i, (x, y) in enumerate([(0.38, -0.37), (0.38, 0.32), (0.97, -0.37), (0.97, 0.32)]):
        b.append(_slab(f"table leg {i}", (x - 0.025, y - 0.025, -0.75), (x + 0.025, y + 0.025, -0.04)))
    b.append(_slab("floor", (-0.6, -1.0, -0.80), (1.4, 1.0, -0.75)))
    b.append(_slab("pedestal", (-0.15, -0.15, -0.75), (0.15, 0.15, -0.02)))
    # shelf unit to the left, open towards -y (the robot): x in [0.10, 0.70], y in [0.55, 0.87]
    b.append(_slab("shelf back", (0.10, 0.84, -0.75), (0.70, 0.87, 1.10)))
    b.append(_slab("shelf side near", (0.07, 0.55, -0.75), (0.10, 0.87, 1.10)))
    b.append(_slab("shelf side far", (0.70, 0.55, -0.75), (0.73, 0.87, 1.10)))
    for z in (-0.20, 0.15, 0.50, 0.85):
        b.append(_slab(f"shelf board {z:+.2f}", (0.10, 0.55, z - 0.015), (0.70, 0.84, z + 0.015)))
    b.append(_slab("shelf top", (0.07, 0.55, 1.10), (0.73, 0.87, 1.13)))
    # wall cupboard to the right, open towards +y: x in [0.20, 0.73], y in [-0.88, -0.55], z in [0.30, 0.95]
    b.append(_slab("cupboard back", (0.20, -0.88, 0.30), (0.70, -0.85, 0.95)))
    b.append(_slab("cupboard bottom", (0.20, -0.88, 0.30), (0.70, -0.55, 0.33)))
    b.append(_slab("cupboard top", (0.20, -0.88, 0.92), (0.70, -0.55, 0.95)))
    b.append(_slab("cupboard side near", (0.17, -0.88, 0.30), (0.20, -0.55, 0.95)))
    b.append(_slab("cupboard side far", (0.70, -0.88, 0.30), (0.73, -0.55, 0.95)))
    b.append(_slab("cupboard shelf", (0.20, -0.85, 0.615), (0.70, -0.55, 0.645)))
    # the door, hinged at the far front edge (x = 0.73, y = -0.55), opened by 80 degrees: it stands out
    # towards the robot's side of the table, leaning a little over the cupboard's front
    opened = math.radians(80.0)
    w, t = 0.53, 0.03
    cx, cy = 0.73 - math.cos(opened) * w / 2, -0.55 + math.sin(opened) * w / 2
    b.append(Box("cupboard door", (cx, cy, 0.625), (w, t, 0.63), -opened))
    return Scene(tuple(b))
