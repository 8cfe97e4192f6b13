"""Ray features of grasp configurations and their PCA projection (thesis 6.5.2).

From each fingertip and from the palm of a cell's resulting configuration, rays are cast towards the object and
each contributes ``exp(-hit distance / scale)`` (0 when nothing is hit within ``max_range``): a summary of the
local shape under the fingertips and the palm only. Fingertip rays fan about the pad normal (the distal link's z
axis, the side that closes onto the object); palm rays leave a grid of points on the palm face along its normal
and a cone about it. Rays are marched by sphere tracing on the object's signed distance field, all rays of all
cells in one batch with finished rays dropped as they finish. The raw vectors are projected onto the leading
principal directions of the training set (:class:`PCAProjection`, 15 as in the thesis).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from learch_torch.tasks.grasp.controller import GraspSet
from learch_torch.tasks.grasp.hand import BarrettHand
from learch_torch.tasks.grasp.objects import ObjectField

__all__ = ["RaySet", "ray_set", "cast_rays", "ray_features", "PCAProjection"]


class RaySet:
    """Ray origins and directions in hand-link coordinates.

    Attributes:
        tip_dirs: (Rt, 3) directions in each distal-link frame, from the fingertip.
        palm_origins: (Rp, 3) origins in the palm frame; palm_dirs: (Rp, 3) directions there.
    """

    def __init__(self, tip_dirs: np.ndarray, palm_origins: np.ndarray, palm_dirs: np.ndarray) -> None:
        self.tip_dirs = tip_dirs
        self.palm_origins = palm_origins
        self.palm_dirs = palm_dirs

    @property
    def size(self) -> int:
        """Rays per cell: 3 fingertips x Rt + Rp."""
        return 3 * len(self.tip_dirs) + len(self.palm_dirs)


def _cone(axis: np.ndarray, perp: np.ndarray, half_angle: float, n: int) -> np.ndarray:
    other = np.cross(axis, perp)
    phis = 2 * np.pi * np.arange(n) / n
    d = np.cos(half_angle) * axis + np.sin(half_angle) * (
        np.cos(phis)[:, None] * perp + np.sin(phis)[:, None] * other
    )
    return d


def ray_set(tip_rings: int = 2, tip_ring_size: int = 6, palm_grid: int = 3, palm_cone: int = 6) -> RaySet:
    """The default rays: per fingertip the pad normal and ``tip_rings`` cones (25 and 50 deg) of
    ``tip_ring_size`` rays; from the palm a ``palm_grid`` x ``palm_grid`` grid of parallel rays over the palm face
    (+-30 x +-40 mm) and a cone of ``palm_cone`` rays at 30 deg from its centre."""
    z, x = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    tips = [z] + [d for k in range(tip_rings) for d in _cone(z, x, math.radians(25 * (k + 1)), tip_ring_size)]
    gx = np.linspace(-0.03, 0.03, palm_grid) if palm_grid > 1 else np.zeros(1)
    gy = np.linspace(-0.04, 0.04, palm_grid) if palm_grid > 1 else np.zeros(1)
    grid = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
    palm_o = np.concatenate([np.c_[grid, np.zeros(len(grid))], np.zeros((palm_cone, 3))])
    palm_d = np.concatenate([np.tile(z, (len(grid), 1)), _cone(z, x, math.radians(30), palm_cone)])
    return RaySet(np.asarray(tips), palm_o, palm_d)


def cast_rays(
    field: ObjectField,
    origins: Tensor,
    directions: Tensor,
    max_range: float = 0.15,
    iters: int = 64,
    tol: float = 5e-4,
) -> Tensor:
    """Distance along each ray to the object's surface, by sphere tracing on its signed distance field.

    Args:
        origins, directions: (N, 3) ray origins and unit directions (object frame).
        max_range: rays that travel this far without a hit miss.
        iters: march steps at most.
        tol: a ray hits where the field falls below this.

    Returns:
        (N,) hit distances, 0 for origins inside the object, ``inf`` for misses.
    """
    n = origins.shape[0]
    s = torch.zeros(n, dtype=origins.dtype, device=origins.device)
    hit = torch.full((n,), math.inf, dtype=origins.dtype, device=origins.device)
    active = torch.arange(n, device=origins.device)
    for _ in range(iters):
        if active.numel() == 0:
            break
        x = origins[active] + s[active, None] * directions[active]
        d = field.distance(x)
        done_hit = d < tol
        hit[active[done_hit]] = s[active[done_hit]]
        s[active] = s[active] + d.clamp(min=tol)
        keep = ~done_hit & (s[active] <= max_range)
        active = active[keep]
    return hit


def ray_features(
    hand: BarrettHand,
    field: ObjectField,
    grasps: GraspSet,
    rays: RaySet,
    scale: float = 0.02,
    max_range: float = 0.15,
) -> Tensor:
    """Raw ray features (C, 3 Rt + Rp): ``exp(-hit distance / scale)`` per ray, 0 for misses.

    Args:
        hand: the hand (for the distal and palm frames).
        field: the object's field.
        grasps: the cells' configurations.
        rays: the ray layout.
        scale: length scale of the response (m).
        max_range: rays longer than this miss.
    """
    dev, dt = grasps.tips.device, grasps.tips.dtype
    C = len(grasps)
    frames = hand.frames(grasps.actuated.double(), list(_DISTAL) + ["bh/palm"]).to(
        dt
    )  # (C, 4, 4, 4) hand frame
    R_h, o_h = grasps.rotation, grasps.origin
    Rw = torch.einsum("cij,cljk->clik", R_h, frames[..., :3, :3])  # (C, 4, 3, 3) link rotations, object frame
    tip_dirs = torch.tensor(rays.tip_dirs, dtype=dt, device=dev)
    d_tip = torch.einsum("cfij,rj->cfri", Rw[:, :3], tip_dirs)  # (C, 3, Rt, 3)
    o_tip = grasps.tips[:, :, None].expand_as(d_tip)
    palm_o = torch.tensor(rays.palm_origins, dtype=dt, device=dev)
    palm_d = torch.tensor(rays.palm_dirs, dtype=dt, device=dev)
    palm_pos = torch.einsum("cij,cj->ci", R_h, frames[:, 3, :3, 3]) + o_h  # (C, 3) palm face centre
    o_palm = torch.einsum("cij,rj->cri", Rw[:, 3], palm_o) + palm_pos[:, None]
    d_palm = torch.einsum("cij,rj->cri", Rw[:, 3], palm_d)
    origins = torch.cat([o_tip.reshape(C, -1, 3), o_palm], 1).reshape(-1, 3)
    dirs = torch.cat([d_tip.reshape(C, -1, 3), d_palm], 1).reshape(-1, 3)
    dist = cast_rays(field, origins, dirs, max_range=max_range)
    return torch.exp(-dist / scale).reshape(C, -1)


_DISTAL = ("bh/f1_distal", "bh/f2_distal", "bh/f3_distal")


class PCAProjection:
    """Centre and project onto the k leading principal directions of the training rows.

    Args:
        mean: (D,) mean of the fitted rows.
        components: (k, D) orthonormal directions, largest variance first, each signed so that its entry of
            largest magnitude is positive (deterministic).
    """

    def __init__(self, mean: np.ndarray, components: np.ndarray) -> None:
        self.mean = np.asarray(mean, dtype=np.float64)
        self.components = np.asarray(components, dtype=np.float64)
        if self.components.ndim != 2 or self.components.shape[1] != self.mean.shape[0]:
            raise ValueError(
                f"PCA components {self.components.shape} do not match the mean {self.mean.shape}"
            )

    @classmethod
    def fit(cls, rows: Tensor | np.ndarray, k: int = 15) -> PCAProjection:
        """Fit on (N, D) rows (computed in float64, by the eigendecomposition of the covariance)."""
        X = torch.as_tensor(rows).double().cpu()
        if X.ndim != 2 or X.shape[0] < 2:
            raise ValueError(f"PCA needs at least two (N, D) rows, got shape {tuple(X.shape)}")
        k = min(int(k), X.shape[1])
        mean = X.mean(0)
        Xc = X - mean
        cov = Xc.T @ Xc / (X.shape[0] - 1)
        evals, evecs = torch.linalg.eigh(cov)
        comps = evecs[:, torch.argsort(evals, descending=True)[:k]].T  # (k, D)
        sign = torch.sign(comps.gather(1, comps.abs().argmax(1, keepdim=True)))
        return cls(mean.numpy(), (comps * sign).numpy())

    @property
    def dim(self) -> int:
        return int(self.components.shape[0])

    def __call__(self, rows: Tensor) -> Tensor:
        """(N, k) projections of (N, D) rows, in their dtype and device."""
        m = torch.as_tensor(self.mean, dtype=rows.dtype, device=rows.device)
        W = torch.as_tensor(self.components, dtype=rows.dtype, device=rows.device)
        return (rows - m) @ W.T

    def state_dict(self) -> dict[str, list]:
        """JSON-able state: ``{"mean": [...], "components": [[...], ...]}``."""
        return {"mean": self.mean.tolist(), "components": self.components.tolist()}

    @classmethod
    def from_state_dict(cls, state: dict) -> PCAProjection:
        try:
            return cls(np.asarray(state["mean"], float), np.asarray(state["components"], float))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"task PCA state must hold 'mean' and 'components' ({exc})") from None


CONTACT_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))  # (palm, f1, f2, f3) group pairs


def contact_features(grasps: GraspSet, closing_limit: float = 2.44, length: float = 0.1) -> Tensor:
    """Contact features of each cell's final configuration (C, 20): what the hand feels where it touches.

    Per group (palm, fingers 1-3) whether it touches (4); the spread over pi and each finger's proximal angle
    over its limit (4: how far the finger closed before touching); for each of the 6 pairs of touching groups
    the cosine between their outward contact normals (-1: opposed, a pinch) and the distance between their
    contact points over ``length`` (0 where either group does not touch: 12). All are invariant to the object's
    pose and to the approach's frame, and local to the contacts as the ray responses are.

    Args:
        grasps: the cells' configurations (``contact``, ``contact_normals``, ``contact_points``, ``actuated``).
        closing_limit: the proximal joint limit (rad).
        length: length scale of the contact distances (m).
    """
    c = grasps.contact.to(grasps.tips.dtype)  # (C, 4)
    n, p = grasps.contact_normals, grasps.contact_points  # (C, 4, 3)
    a, b = (torch.tensor(v, device=c.device) for v in zip(*CONTACT_PAIRS, strict=True))
    both = c[:, a] * c[:, b]  # (C, 6)
    cos = (n[:, a] * n[:, b]).sum(-1) * both
    dist = (p[:, a] - p[:, b]).norm(dim=-1) / length * both
    q = grasps.actuated
    joints = torch.cat([q[:, :1] / math.pi, q[:, 1:] / closing_limit], 1)
    return torch.cat([c, joints, cos, dist], 1)
