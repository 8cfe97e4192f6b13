"""The GraspIt!-like controller (thesis 6.5.2), batched over every cell of the preshape grid.

A preshape is (roll about the approach axis, finger spread, standoff). The wrist axis is fixed to the approach
direction a (a unit vector towards the object centre c) with the palm facing the object: the hand's z axis is
a, its x axis ``cos(roll) e1 + sin(roll) e2`` for a fixed basis (e1, e2) of the plane normal to a. With the
fingers open (proximal angles 0, spread set), the palm centre moves along the line ``c - t a`` from far away
until a body sphere first touches the object (sphere tracing on the signed distance field), backs off by the
standoff, and then each finger closes, proximal and distal joints together (distal = proximal / 3), until one
of its spheres touches the object or the proximal joint reaches its limit. Finger-finger and finger-palm
collisions are not modelled, nor the TorqueSwitch breakaway of the distal link after a proximal contact.

Every step is one tensor program over all cells: the approach over the (roll, spread) pairs, the closing over
(cells, closing steps, finger spheres), the final configuration over the cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from learch_torch.tasks.grasp.hand import BarrettHand
from learch_torch.tasks.grasp.objects import ObjectField

__all__ = [
    "ClosingTable",
    "closing_table",
    "PreshapeGrid",
    "GraspSet",
    "approach_basis",
    "hand_rotations",
    "simulate_grasps",
]


@dataclass(frozen=True)
class PreshapeGrid:
    """The discretised preshape space: rolls x spreads x standoffs cells, roll-major (thesis: 2,496 cells).

    Args:
        rolls: rolls ``2 pi k / rolls``, k = 0..rolls-1 (rad).
        spreads: spreads evenly over ``[0, max_spread]`` (rad).
        standoffs: standoffs evenly over ``[min_standoff, max_standoff]`` (m).
    """

    rolls: int = 24
    spreads: int = 13
    standoffs: int = 8
    max_spread: float = math.pi
    min_standoff: float = 0.0
    max_standoff: float = 0.07

    def __post_init__(self) -> None:
        for name in ("rolls", "spreads", "standoffs"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"task.preshapes.{name} must be a positive integer, got {v!r}")
        if not 0 < self.max_spread <= math.pi:
            raise ValueError(f"task.preshapes.max_spread must lie in (0, pi], got {self.max_spread!r}")
        if not 0 <= self.min_standoff <= self.max_standoff:
            raise ValueError("task.preshapes needs 0 <= min_standoff <= max_standoff")

    @property
    def size(self) -> int:
        return self.rolls * self.spreads * self.standoffs

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The roll, spread and standoff values (each 1-D, float64)."""
        return (
            2 * np.pi * np.arange(self.rolls) / self.rolls,
            np.linspace(0.0, self.max_spread, self.spreads),
            np.linspace(self.min_standoff, self.max_standoff, self.standoffs),
        )

    def values(self) -> np.ndarray:
        """(C, 3) float64 (roll, spread, standoff) of every cell, roll-major."""
        r, s, d = self.axes()
        return np.stack(np.meshgrid(r, s, d, indexing="ij"), -1).reshape(-1, 3)

    def nearest(self, roll: float, spread: float, standoff: float, where: str = "grasp") -> int:
        """The cell nearest a preshape (roll taken modulo 2 pi); out-of-range spread or standoff raise.

        Raises:
            ValueError: spread outside ``[0, max_spread]`` or standoff outside the standoff range (by more than
                half a grid step), naming ``where``.
        """
        r, s, d = self.axes()
        tol_s = 0.5 * (s[1] - s[0]) if len(s) > 1 else 1e-9
        tol_d = 0.5 * (d[1] - d[0]) if len(d) > 1 else 1e-9
        if not (-1e-9 <= spread <= self.max_spread + 1e-9):
            raise ValueError(f"{where}: spread {spread!r} rad lies outside [0, {self.max_spread:.4g}]")
        if not (self.min_standoff - tol_d <= standoff <= self.max_standoff + tol_d):
            raise ValueError(
                f"{where}: standoff {standoff!r} m lies outside [{self.min_standoff:.4g}, {self.max_standoff:.4g}]"
            )
        del tol_s
        step = 2 * np.pi / self.rolls
        i = int(np.rint((roll % (2 * np.pi)) / step)) % self.rolls
        j = int(np.argmin(np.abs(s - spread)))
        k = int(np.argmin(np.abs(d - standoff)))
        return (i * self.spreads + j) * self.standoffs + k


@dataclass
class GraspSet:
    """The grasp configuration of every cell (C cells), in the object's frame.

    Attributes:
        preshape: (C, 3) roll, spread, standoff.
        actuated: (C, 4) spread and the three proximal angles after closing.
        rotation: (C, 3, 3) ``R_object_hand`` (columns: the hand's x, y, z axes).
        origin: (C, 3) hand frame origin.
        palm_distance: (C,) distance of the palm face centre from the object centre along the approach.
        points: (C, P, 3) body sphere centres.
        clearance: (C, P) signed distance minus radius of every sphere.
        tips: (C, 3, 3) fingertip points.
        contact: (C, 4) bool, palm and fingers 1-3 touching (clearance below the tolerance).
        contact_points: (C, 4, 3) nearest surface point of the closest sphere of each group.
        contact_normals: (C, 4, 3) outward surface normals there.
    """

    preshape: Tensor
    actuated: Tensor
    rotation: Tensor
    origin: Tensor
    palm_distance: Tensor
    points: Tensor
    clearance: Tensor
    tips: Tensor
    contact: Tensor
    contact_points: Tensor
    contact_normals: Tensor

    def __len__(self) -> int:
        return int(self.preshape.shape[0])

    def to_world(self, local: Tensor, cells: Tensor | slice = slice(None)) -> Tensor:
        """Hand-frame points ``(C', ..., 3)`` of the given cells in the object's frame."""
        R, o = self.rotation[cells], self.origin[cells]
        flat = local.reshape(local.shape[0], -1, 3)
        return (flat @ R.transpose(1, 2) + o[:, None]).reshape(local.shape)


def approach_basis(approach: Tensor) -> Tensor:
    """(3, 3) rows (e1, e2, a): an orthonormal basis with a the unit approach direction.

    e1 is the world axis least aligned with a, made orthogonal to it (ties go to x, then y), e2 = a x e1.
    """
    a = approach / approach.norm()
    u = torch.zeros_like(a)
    u[int(torch.argmin(a.abs()))] = 1.0
    e1 = u - (u @ a) * a
    e1 = e1 / e1.norm()
    return torch.stack([e1, torch.linalg.cross(a, e1), a])


def hand_rotations(approach: Tensor, rolls: Tensor) -> Tensor:
    """``R_object_hand`` (N, 3, 3) for rolls (N,): z along the approach, x at angle roll from e1."""
    e1, e2, a = approach_basis(approach)
    c, s = torch.cos(rolls)[:, None], torch.sin(rolls)[:, None]
    x = c * e1 + s * e2
    y = torch.linalg.cross(a.expand_as(x), x, dim=1)
    return torch.stack([x, y, a.expand_as(x)], dim=2)


COARSE = 8  # table steps per coarse closing step


@dataclass
class ClosingTable:
    """Hand-frame body points and fingertips of the closing fingers per spread, all fingers at each angle.

    Attributes:
        spreads: (S,) spreads (rad).
        points: (S, K, P, 3) float64 body points with every proximal angle at step k (palm points constant).
        tips: (S, K, 3, 3) float64 fingertips.
    """

    spreads: Tensor
    points: Tensor
    tips: Tensor


def closing_table(hand: BarrettHand, grid: PreshapeGrid, steps: int, device: torch.device) -> ClosingTable:
    """The :class:`ClosingTable` of ``hand`` for the grid's spreads and ``steps`` angles over [0, 2.44] (cached
    on the hand, by pytorch-kinematics forward kinematics of S x K configurations)."""
    cache = hand.__dict__.setdefault("_closing_tables", {})
    dev = torch.device(device)
    key = (tuple(np.round(grid.axes()[1], 12)), int(steps), str(dev))
    if key not in cache:
        spreads = torch.tensor(grid.axes()[1], dtype=torch.float64, device=dev)
        theta = torch.linspace(0.0, float(hand.upper[1]), steps, dtype=torch.float64, device=dev)
        q = torch.zeros(len(spreads), steps, 4, dtype=torch.float64, device=dev)
        q[..., 0] = spreads[:, None]
        q[..., 1:] = theta[None, :, None]
        cache[key] = ClosingTable(spreads, hand.points(q), hand.fingertips(q))
    return cache[key]


def _approach_distance(
    field: ObjectField, rel: Tensor, radii: Tensor, a: Tensor, start: float, stop: float, iters: int = 96
) -> Tensor:
    """Largest t <= start where spheres at ``c + rel - t a`` first touch the object, by sphere tracing.

    Pairs whose clearance has converged (below 0.2 mm) or that passed ``stop`` leave the batch, so later steps
    look up only the pairs still moving. The start is lowered to the first t at which some sphere of a pair
    could reach the object's bounding sphere (nothing closer can touch), which changes no answer.

    Args:
        rel: (N, P, 3) sphere centres relative to the palm-face centre placed at the object centre.
        radii: (P,) radii.
        a: (3,) approach direction.
        start, stop: the palm's distance range along the approach (stop: the hand passed the object).

    Returns:
        (N,) contact distances t (``stop`` where nothing is touched).
    """
    c = field.center.to(rel)
    # |c + rel - t a - c| >= t - rel . a, so no sphere touches while t > radius + r + rel . a (+ 1 cm)
    safe = ((rel @ a) + radii).amax(dim=1) + field.radius + 0.01
    t = torch.clamp(safe, max=start)
    base = c + rel  # (N, P, 3)
    active = torch.arange(rel.shape[0], device=rel.device)
    for _ in range(iters):
        ta = t[active]
        d = field.distance(base[active] - ta[:, None, None] * a)  # (n, P)
        clear = (d - radii).min(dim=1).values
        step = torch.clamp(clear, min=0.0, max=0.02) * (clear > 2e-4)
        moving = step > 0
        if not bool(moving.any()):
            break
        tn = torch.clamp(ta - 0.98 * step, min=stop)
        t[active] = tn
        active = active[moving & (tn > stop)]
        if active.numel() == 0:
            break
    return t


def simulate_grasps(
    hand: BarrettHand,
    field: ObjectField,
    approach: Tensor | np.ndarray,
    grid: PreshapeGrid,
    closing_steps: int = 97,
    contact_tolerance: float = 0.004,
    chunk: int = 1024,
) -> GraspSet:
    """Run the controller for every cell of ``grid`` on one object and approach direction.

    Args:
        hand: the Barrett hand.
        field: the object's signed distance field.
        approach: (3,) direction towards the object centre (normalised here).
        grid: the preshape cells.
        closing_steps: proximal angles of the kinematic table from 0 to the limit; every COARSE-th is tried
            first, then the steps of the bracket, and the contact angle is interpolated linearly between the last
            free and the first touching step.
        contact_tolerance: a group (palm, finger) touches when a sphere's clearance is below this (m).
        chunk: cells per closing batch (bounds memory at chunk x steps x finger spheres).

    Returns:
        The :class:`GraspSet` of all C cells (float32 on the field's device).
    """
    dev, dt = field.device, torch.float32
    a = torch.as_tensor(np.asarray(approach, dtype=np.float64), device=dev)
    n = float(a.norm())
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError("the approach direction must be a non-zero finite vector")
    a = (a / n).to(dt)
    pre = torch.tensor(grid.values(), dtype=dt, device=dev)  # (C, 3)
    rolls, spreads, standoffs = (torch.tensor(v, dtype=dt, device=dev) for v in grid.axes())
    R, S, D = len(rolls), len(spreads), len(standoffs)
    radii = hand.point_radius.to(device=dev, dtype=dt)
    zp = hand.palm_z

    # ---- approach: the open hand per (roll, spread) pair
    open_q = torch.zeros(S, 4, dtype=torch.float64, device=dev)
    open_q[:, 0] = spreads.double()
    open_pts = hand.points(open_q).to(dt)  # (S, P, 3) hand frame
    rot = hand_rotations(a, rolls)  # (R, 3, 3)
    rel = torch.einsum("rij,spj->rspi", rot, open_pts) - zp * a  # palm face at the centre
    rel = rel.reshape(R * S, -1, 3)
    far = field.radius + 0.25
    t_contact = _approach_distance(field, rel, radii, a, start=far, stop=-field.radius - 0.05)
    t = (t_contact.view(R, S, 1) + standoffs.view(1, 1, D)).reshape(-1)  # (C,)
    rot_c = rot.repeat_interleave(S * D, dim=0)  # (C, 3, 3)
    c = field.center.to(dt)
    origin = c - (t + zp)[:, None] * a  # (C, 3)

    # ---- closing: fingers 1-3 over a fine table of proximal angles per spread (cached on the hand)
    table = closing_table(hand, grid, closing_steps, dev)
    group = hand.point_group.to(dev)
    finger_pts = torch.nonzero(group > 0).squeeze(1)
    fgroup = group[finger_pts] - 1  # (Pf,) finger of each sphere
    K = closing_steps
    coarse = torch.arange(0, K, COARSE, device=dev)
    if int(coarse[-1]) != K - 1:
        coarse = torch.cat([coarse, torch.tensor([K - 1], device=dev)])
    spread_of = torch.arange(R * S * D, device=dev) // D % S  # (C,)
    fmask = torch.nn.functional.one_hot(fgroup, 3).bool()  # (Pf, 3)
    r_f = radii[finger_pts]
    big = torch.finfo(dt).max
    C = R * S * D

    table_f = table.points.to(dt)

    def finger_clearance(cells: Tensor, steps: Tensor, finger: int | None = None) -> Tensor:
        """(c, k, 3) clearance of each finger at table steps (c, k) or (k,); (c, k) of one ``finger`` only
        (its spheres alone are looked up)."""
        s_idx = spread_of[cells]
        st = steps if steps.ndim == 2 else steps.expand(len(s_idx), -1)
        pts = finger_pts if finger is None else finger_pts[fgroup == finger]
        local = table_f[s_idx[:, None], st][:, :, pts]  # (c, k, Pf, 3)
        world = torch.einsum("cij,ckpj->ckpi", rot_c[cells], local) + origin[cells, None, None]
        if finger is not None:
            return (field.distance(world) - radii[pts]).amin(dim=2)
        clear = field.distance(world) - r_f
        return torch.where(fmask[None, None], clear[..., None], big).amin(dim=2)

    index = torch.empty(C, 3, dtype=dt, device=dev)  # fractional table index of each finger's contact
    for lo in range(0, C, chunk):
        cells = torch.arange(lo, min(lo + chunk, C), device=dev)
        pc = finger_clearance(cells, coarse)  # (c, kc, 3)
        touching = pc <= 0
        first = torch.where(touching.any(1), touching.float().argmax(1), len(coarse))  # (c, 3)
        # refine between the last free coarse step and the first touching one, finger by finger
        lo_step = coarse[(first - 1).clamp(min=0)]  # (c, 3)
        sub = lo_step[..., None] + torch.arange(COARSE + 1, device=dev)  # (c, 3, COARSE + 1)
        sub = sub.clamp(max=K - 1)
        out = torch.empty(len(cells), 3, dtype=dt, device=dev)
        for f in range(3):
            pf = finger_clearance(cells, sub[:, f], f)  # (c, COARSE + 1)
            t_hit = pf <= 0
            j = torch.where(t_hit.any(1), t_hit.float().argmax(1), COARSE)
            jp = (j - 1).clamp(min=0)
            cp, cf = pf.gather(1, jp[:, None])[:, 0], pf.gather(1, j.clamp(max=COARSE)[:, None])[:, 0]
            frac = torch.where(cp - cf > 1e-9, cp / (cp - cf).clamp(min=1e-9), torch.zeros_like(cp)).clamp(
                0, 1
            )
            idx = sub[:, f].gather(1, jp[:, None])[:, 0].to(dt) + frac
            idx = torch.where((first[:, f] == 0) | (j == 0), sub[:, f, 0].to(dt), idx)
            idx = torch.where(first[:, f] == len(coarse), torch.full_like(idx, K - 1), idx)
            out[:, f] = idx
        index[cells] = out.clamp(0, K - 1)

    # ---- the final configurations, interpolated in the table (its step is 2.44 / (K - 1) rad)
    i0 = index.floor().long().clamp(max=K - 2)
    w = (index - i0.to(dt))[..., None]  # (C, 3, 1)
    step = float(hand.upper[1]) / (K - 1)
    actuated = torch.cat([pre[:, 1:2], index * step], dim=1)  # (C, 4)
    P = hand.num_points
    pts_h = torch.empty(C, P, 3, dtype=dt, device=dev)
    palm_pts = torch.nonzero(group == 0).squeeze(1)
    pts_h[:, palm_pts] = table.points[0, 0, palm_pts].to(dt)
    tips_h = torch.empty(C, 3, 3, dtype=dt, device=dev)
    for f in range(3):
        mine = finger_pts[fgroup == f]
        a0 = table.points[spread_of, i0[:, f]][:, mine].to(dt)
        a1 = table.points[spread_of, i0[:, f] + 1][:, mine].to(dt)
        pts_h[:, mine] = a0 + w[:, f, None] * (a1 - a0)
        t0 = table.tips[spread_of, i0[:, f], f].to(dt)
        t1 = table.tips[spread_of, i0[:, f] + 1, f].to(dt)
        tips_h[:, f] = t0 + w[:, f] * (t1 - t0)
    points = torch.einsum("cij,cpj->cpi", rot_c, pts_h) + origin[:, None]
    tips = torch.einsum("cij,cfj->cfi", rot_c, tips_h) + origin[:, None]
    d, grad = field(points)
    clearance = d - radii
    normals = grad / grad.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    member = torch.nn.functional.one_hot(group, 4).bool()  # (P, 4)
    per_group = torch.where(member[None], clearance[..., None], big)  # (C, P, 4)
    best = per_group.argmin(dim=1)  # (C, 4) the closest sphere of each group
    min_clear = per_group.gather(1, best[:, None]).squeeze(1)
    idx = best[..., None].expand(-1, -1, 3)
    near_pts, near_d = points.gather(1, idx), d.gather(1, best)
    near_n = normals.gather(1, idx)
    contact_points = near_pts - near_d[..., None] * near_n
    return GraspSet(
        preshape=pre,
        actuated=actuated,
        rotation=rot_c,
        origin=origin,
        palm_distance=t,
        points=points,
        clearance=clearance,
        tips=tips,
        contact=min_clear < contact_tolerance,
        contact_points=contact_points,
        contact_normals=near_n,
    )
