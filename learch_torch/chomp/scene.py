"""A world of boxes, with exact signed distances (the oracle for the distance field and the dense check).

A box has a centre, full side lengths and a yaw (a turn about the vertical axis, for an opened door).
World coordinates are those of the robot's base plate, z up, the robot facing +x.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = ["Box", "Scene", "household_scene", "scene_from_config"]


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

    def to_dict(self) -> list[dict]:
        """Plain form for JSON."""
        return [b.to_dict() for b in self.boxes]


def scene_from_config(boxes: Iterable[Mapping]) -> Scene:
    """Build a scene from mappings with keys ``name``, ``center``, ``size`` and optionally ``yaw``."""
    out = []
    for i, b in enumerate(boxes):
        missing = {"center", "size"} - set(b)
        if missing:
            raise ValueError(f"box {i} lacks {sorted(missing)}")
        out.append(
            Box(str(b.get("name", f"box{i}")), tuple(b["center"]), tuple(b["size"]), float(b.get("yaw", 0.0)))
        )
    return Scene(tuple(out))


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
