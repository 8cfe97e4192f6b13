"""A world of boxes, with exact signed distances (the oracle for the distance field and the dense check).

A box has a centre, full side lengths and a yaw (a turn about the vertical axis, for an opened door).
World coordinates are those of the robot's base plate, z up, the robot facing +x. This module is geometry only:
reading scenes from plain data and YAML/JSON files (with meshes) is :mod:`learch_torch.chomp.scene_files`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = ["Box", "Scene", "household_scene", "segment_box_distance"]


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


_PAIRS = tuple(zip(*itertools.combinations(range(6), 2), strict=True))  # the 15 pairs of the 6 face planes


def _to_box_frames(points: Tensor, centers: Tensor, cos: Tensor, sin: Tensor) -> Tensor:
    """Points ``(n, 3)`` in the frame of every box ``(K,)``: ``(n, K, 3)``."""
    r = points[:, None, :] - centers  # (n, K, 3)
    return torch.stack([cos * r[..., 0] + sin * r[..., 1], -sin * r[..., 0] + cos * r[..., 1], r[..., 2]], -1)


def _segment_blocks(a: Tensor, b: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Segment ends ``(..., 3)`` each flattened to ``(n, 3)``, and an empty ``(n,)`` result; checks the shapes."""
    if a.shape != b.shape or a.shape[-1:] != (3,):
        raise ValueError(
            f"segment ends need matching shapes (..., 3), got {tuple(a.shape)}, {tuple(b.shape)}"
        )
    fa, fb = a.reshape(-1, 3), b.reshape(-1, 3)
    return fa, fb, torch.empty(fa.shape[0], dtype=fa.dtype, device=fa.device)


def _box_sdf(local: Tensor, halves: Tensor) -> Tensor:
    """Signed distance of points ``(..., 3)`` in a box's frame to the box of half sides ``halves``: ``(...)``."""
    q = local.abs() - halves
    return torch.linalg.vector_norm(q.clamp(min=0), dim=-1) + q.max(dim=-1).values.clamp(max=0)


def segment_box_distance(p: Tensor, d: Tensor, halves: Tensor) -> Tensor:
    """Exact minimum of a box's signed distance along segments, in closed form.

    In the box's frame the segment is ``x(t) = p + t d``, ``t in [0, 1]``, and the signed distance
    ``s(x) = ||max(|x| - h, 0)|| + min(max_i (|x_i| - h_i), 0)`` is convex in t, so its minimum is attained at one
    of a few candidates, at each of which ``s`` is evaluated exactly:

    - outside, ``s^2 = sum_i max(|x_i(t)| - h_i, 0)^2`` is a quadratic between the (at most 6) values of t where
      a coordinate crosses a face plane ``x_i = +-h_i``; on each of the 7 pieces the quadratic's stationary point
      ``t* = -sum u_i v_i / sum v_i^2`` (``u_i = sgn_i p_i - h_i``, ``v_i = sgn_i d_i`` over the coordinates out
      of the slab) is clipped to the piece;
    - inside, ``s = max_j (alpha_j + t beta_j)`` over the 6 face planes is piecewise linear, its minimum at an end
      or where two planes' lines cross (15 pairs).

    Args:
        p: ``(P, 3)`` segment starts in the box frame.
        d: ``(P, 3)`` segment directions (end minus start), in the box frame.
        halves: ``(P, 3)`` half side lengths, > 0.

    Returns:
        ``(P,)`` the minimum of the signed distance along each segment (m), negative where it enters the box.
    """
    zero, one = torch.zeros_like(p[:, :1]), torch.ones_like(p[:, :1])
    moving = d != 0
    step = torch.where(moving, d, torch.ones_like(d))
    cross = torch.where(moving.repeat(1, 2), torch.cat([halves - p, -halves - p], 1) / step.repeat(1, 2), 0)
    knots = torch.cat([zero, one, cross.clamp(0, 1)], 1).sort(dim=1).values  # (P, 8)
    lo, hi = knots[:, :-1], knots[:, 1:]  # (P, 7) the pieces
    mid = 0.5 * (lo + hi)
    x_mid = p.unsqueeze(1) + mid.unsqueeze(-1) * d.unsqueeze(1)  # (P, 7, 3)
    sgn = torch.sign(x_mid) * (x_mid.abs() > halves.unsqueeze(1))  # 0 inside the slab
    u = sgn * p.unsqueeze(1) - halves.unsqueeze(1) * sgn.abs()
    v = sgn * d.unsqueeze(1)
    den = (v * v).sum(-1)
    stat = -(u * v).sum(-1) / torch.where(den > 0, den, torch.ones_like(den))
    t_out = torch.minimum(torch.maximum(torch.where(den > 0, stat, mid), lo), hi)  # (P, 7)
    best = _along(p, d, halves, torch.cat([zero, one, t_out], 1))
    # a segment entering the box has a piece inside it whose midpoint scores < 0: only those need the lines
    enter = torch.nonzero(best < 0).squeeze(1)
    if enter.numel():
        pe, de, he = p[enter], d[enter], halves[enter]
        alpha = torch.cat([pe - he, -pe - he], 1)  # (E, 6) the face planes' lines alpha + t beta
        beta = torch.cat([de, -de], 1)
        i, j = list(_PAIRS[0]), list(_PAIRS[1])
        slope = beta[:, i] - beta[:, j]
        meet = (alpha[:, j] - alpha[:, i]) / torch.where(slope != 0, slope, torch.ones_like(slope))
        t_in = torch.where(slope != 0, meet, 0).clamp(0, 1)  # (E, 15)
        best[enter] = torch.minimum(best[enter], _along(pe, de, he, t_in))
    return best


def _along(p: Tensor, d: Tensor, halves: Tensor, t: Tensor) -> Tensor:
    """Smallest signed distance at the points ``p + t d`` of segments ``(P, 3)``, ``t`` ``(P, C)``: ``(P,)``."""
    return _box_sdf(p.unsqueeze(1) + t.unsqueeze(-1) * d.unsqueeze(1), halves.unsqueeze(1)).amin(dim=1)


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
            local = _to_box_frames(flat[i : i + chunk], centers, cos, sin)  # (n, K, 3)
            out[i : i + chunk] = _box_sdf(local, halves).min(dim=1).values
        return out.reshape(points.shape[:-1])

    def segment_distance(self, a: Tensor, b: Tensor, chunk: int = 1 << 13) -> Tensor:
        """Exact signed distance from segments to the nearest box (capsule clearance is this minus the radius).

        The minimum over the segment ``p(t) = a + t (b - a)``, ``t in [0, 1]``, of the boxes' signed distance,
        in closed form (:func:`segment_box_distance`). Only (segment, box) pairs that can hold the minimum are
        solved: a box whose distance at the segment's midpoint, less half the segment's length (distances are
        1-Lipschitz), or whose distance to the segment's bounding box exceeds the smallest distance seen at the
        segment's ends and midpoint cannot hold it and is skipped; the skip is exact.

        Args:
            a, b: ``(..., 3)`` segment ends, world coordinates.
            chunk: segments per block.

        Returns:
            ``(...)`` distances (m), in the inputs' dtype and device.
        """
        fa, fb, out = _segment_blocks(a, b)
        centers, halves, cos, sin = _box_tensors(self.boxes, fa)
        for i in range(0, fa.shape[0], chunk):
            pa = _to_box_frames(fa[i : i + chunk], centers, cos, sin)  # (n, K, 3)
            d = _to_box_frames(fb[i : i + chunk], centers, cos, sin) - pa  # (n, K, 3)
            pb = pa + d
            ends = _box_sdf(torch.stack([pa, pa + 0.5 * d, pb], 0), halves)  # (3, n, K) a, middle, b
            seen = ends.amin(dim=0).amin(dim=1)  # (n,) an upper bound of the minimum
            half = 0.5 * torch.linalg.vector_norm(d[:, 0], dim=-1)  # (n,) half the length
            low = ends[1] - half.unsqueeze(1)  # (n, K) lower bounds of the minimum
            gap = torch.maximum(torch.minimum(pa, pb) - halves, -halves - torch.maximum(pa, pb)).clamp(min=0)
            apart = torch.linalg.vector_norm(gap, dim=-1)  # (n, K) > 0: the bounding box misses the box
            low = torch.where(apart > 0, torch.maximum(low, apart), low)
            seg, box = torch.nonzero(low <= seen.unsqueeze(1), as_tuple=True)
            found = segment_box_distance(pa[seg, box], d[seg, box], halves[box])  # (P,)
            out[i : i + chunk] = seen.scatter_reduce(0, seg, found, reduce="amin")
        return out.reshape(a.shape[:-1])

    def segment_distance_search(
        self, a: Tensor, b: Tensor, iterations: int = 32, chunk: int = 1 << 15
    ) -> Tensor:
        """A lower bound of :meth:`segment_distance` by golden-section search (the dense check's former method,
        kept as the reference its replacement is tested and timed against).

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
            ``(...)`` lower bounds (m).
        """
        fa, fb, out = _segment_blocks(a, b)
        centers, halves, cos, sin = _box_tensors(self.boxes, fa)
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
