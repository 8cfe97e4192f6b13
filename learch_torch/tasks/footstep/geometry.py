"""The quadruped and the decision: stances, the crawl order, the 31 x 31 candidate square and support triangles.

Frames: the *map* frame has x along the height map's columns and y along its rows, in metres from the centre of
cell (0, 0). The *body* frame has x forward (along the heading) and y to the left; ``R(heading)`` maps body
vectors into the map frame. A stance is four foot positions in the map frame, listed as
``[left-hind, left-front, right-hind, right-front]``, which is also the crawl order (the lateral sequence
LH -> LF -> RH -> RF): the foot after foot k is ``(k + 1) % 4``.

Robot numbers are LittleDog's (RobotLocomotion/LittleDog ``LittleDog.urdf`` and ``LittleDog.m``, see
``docs/footstep.md``): hip roll axes at (+-0.101, +-0.03625) m from the body centre, home feet 0.074 m to each
side, a reach of 0.114 m about the hip. The nominal stance is the rectangle (+-0.101, +-0.074): 20.2 x 14.8 cm.

Everything here is a batched torch function: stances (N, 4, 2), headings (N,), feet (N,) int64, candidates
(N, M, 2); dtype and device follow the stance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

FOOT_NAMES = ("left-hind", "left-front", "right-hind", "right-front")
FRONT = (False, True, False, True)
# body-frame nominal feet and hips, ordered as FOOT_NAMES (x forward, y left)
NOMINAL_FEET = ((-0.101, 0.074), (0.101, 0.074), (-0.101, -0.074), (0.101, -0.074))
HIPS = ((-0.101, 0.03625), (0.101, 0.03625), (-0.101, -0.03625), (0.101, -0.03625))
REACH = 0.114


def rotation(heading: torch.Tensor) -> torch.Tensor:
    """(N, 2, 2) rotations ``R(heading)`` taking body-frame vectors to the map frame."""
    c, s = torch.cos(heading), torch.sin(heading)
    return torch.stack([torch.stack([c, -s], -1), torch.stack([s, c], -1)], -2)


def to_map(body: torch.Tensor, origin: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
    """Map-frame points of body-frame points ``body`` (N, K, 2) for bodies at ``origin`` (N, 2), ``heading`` (N,)."""
    return origin[:, None, :] + body @ rotation(heading).transpose(1, 2)


def to_body(points: torch.Tensor, origin: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
    """Body-frame coordinates of map points ``points`` (N, K, 2): the inverse of :func:`to_map`."""
    return (points - origin[:, None, :]) @ rotation(heading)


def inscribed_radius(a: torch.Tensor, b: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """Radius of the largest circle inside triangles (a, b, c): ``2 * area / perimeter`` (0 when degenerate).

    Args:
        a, b, c: (..., 2) vertices.

    Returns:
        (...) radii, the stability measure of thesis Fig. 6.5.
    """
    ab, ac = b - a, c - a
    area2 = (ab[..., 0] * ac[..., 1] - ab[..., 1] * ac[..., 0]).abs()
    perimeter = (b - a).norm(dim=-1) + (c - b).norm(dim=-1) + (a - c).norm(dim=-1)
    return area2 / perimeter.clamp_min(1e-12)


@dataclass(frozen=True)
class Robot:
    """A LittleDog-sized quadruped walking a crawl gait, and where it may put the next foot.

    Args:
        stride: how far each foot advances per crawl cycle (m); the body advances stride / 4 per step.
        grid: candidates per side of the square (31: 961 candidates, thesis 6.5.1).
        spacing: distance between neighbouring candidates (m).
    """

    stride: float = 0.12
    grid: int = 31
    spacing: float = 0.01

    def __post_init__(self) -> None:
        if not isinstance(self.grid, int) or self.grid < 2:
            raise ValueError(f"task.robot.grid must be an integer >= 2, got {self.grid!r}")
        if not self.spacing > 0 or not self.stride > 0:
            raise ValueError(
                f"task.robot.spacing and stride must be > 0, got {self.spacing!r}, {self.stride!r}"
            )

    @property
    def num_candidates(self) -> int:
        return self.grid * self.grid

    def offsets(self, dtype: torch.dtype = torch.float64, device: torch.device | str = "cpu") -> torch.Tensor:
        """(M, 2) body-frame offsets of the candidates from the square's centre, row-major over (forward, left).

        Candidate ``i * grid + j`` is ``((i - h) * spacing, (j - h) * spacing)`` with ``h = (grid - 1) / 2``.
        """
        h = (self.grid - 1) / 2
        ax = (torch.arange(self.grid, dtype=dtype, device=device) - h) * self.spacing
        fwd, left = torch.meshgrid(ax, ax, indexing="ij")
        return torch.stack([fwd.reshape(-1), left.reshape(-1)], -1)

    def centroid(self, stance: torch.Tensor) -> torch.Tensor:
        """(N, 2) centre of the four feet: the body position of a stance (N, 4, 2)."""
        return stance.mean(dim=1)

    def nominal_target(self, stance: torch.Tensor, heading: torch.Tensor, foot: torch.Tensor) -> torch.Tensor:
        """(N, 2) the kinematic default for the next foothold of ``foot``: the centre of the candidate square.

        In a steady crawl the swing foot lands ``5/8`` of a stride ahead of its nominal body-frame position
        measured from the current centroid (it lifts ``3/8`` of a stride behind it). Defined from the stance's
        centroid and heading alone, so it turns with the robot (thesis footnote 4).
        """
        nominal = torch.as_tensor(NOMINAL_FEET, dtype=stance.dtype, device=stance.device)[foot]  # (N, 2)
        ahead = nominal + torch.tensor([0.625 * self.stride, 0.0], dtype=stance.dtype, device=stance.device)
        return to_map(ahead[:, None, :], self.centroid(stance), heading)[:, 0]

    def candidates(self, stance: torch.Tensor, heading: torch.Tensor, foot: torch.Tensor) -> torch.Tensor:
        """(N, M, 2) map-frame candidates: the square of offsets centred on the nominal target, turned by heading."""
        centre = self.nominal_target(stance, heading, foot)
        return to_map(
            self.offsets(stance.dtype, stance.device)[None].expand(len(stance), -1, -1), centre, heading
        )

    def snap(self, stance: torch.Tensor, heading: torch.Tensor, foot: torch.Tensor, point: torch.Tensor):
        """Nearest candidate to map points ``point`` (N, 2).

        Returns:
            (index (N,) int64, distance (N,) from the point to that candidate, inside (N,) bool: whether the
            point lies within the square, half a spacing beyond its outer candidates included).
        """
        centre = self.nominal_target(stance, heading, foot)
        local = to_body(point[:, None, :], centre, heading)[:, 0] / self.spacing + (self.grid - 1) / 2
        ij = torch.round(local)
        inside = ((local >= -0.5) & (local <= self.grid - 0.5)).all(-1)
        ij = ij.clamp(0, self.grid - 1).long()
        idx = ij[:, 0] * self.grid + ij[:, 1]
        cand = to_map(((ij.to(stance.dtype) - (self.grid - 1) / 2) * self.spacing)[:, None], centre, heading)[
            :, 0
        ]
        return idx, (cand - point).norm(dim=-1), inside

    def hips(self, stance: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
        """(N, 4, 2) map-frame hip positions of the body standing on ``stance``."""
        h = torch.as_tensor(HIPS, dtype=stance.dtype, device=stance.device)
        return to_map(h[None].expand(len(stance), -1, -1), self.centroid(stance), heading)

    def initial_stance(self, centre: np.ndarray, heading: float, first_foot: int = 0) -> np.ndarray:
        """(4, 2) a steady-crawl stance about ``centre`` whose next swing foot is ``first_foot``.

        Foot ``(first_foot + m) % 4`` sits ``(2m - 3) / 8`` of a stride ahead of its nominal position, so each
        step of the gait looks alike.
        """
        body = np.array(NOMINAL_FEET, dtype=np.float64)
        for m in range(4):
            body[(first_foot + m) % 4, 0] += (2 * m - 3) / 8 * self.stride
        c, s = np.cos(heading), np.sin(heading)
        return np.asarray(centre, dtype=np.float64) + body @ np.array([[c, s], [-s, c]])


def step_stance(stance: torch.Tensor, foot: torch.Tensor, foothold: torch.Tensor) -> torch.Tensor:
    """(N, 4, 2) stances after moving ``foot`` (N,) to ``foothold`` (N, 2)."""
    out = stance.clone()
    out[torch.arange(len(stance), device=stance.device), foot] = foothold
    return out


def resulting_support(stance: torch.Tensor, foot: torch.Tensor, candidates: torch.Tensor) -> torch.Tensor:
    """(N, M) inscribed radius of the support triangle after the step: the new foothold and the two feet that
    stay down while the next foot of the crawl, ``(foot + 1) % 4``, swings.

    Args:
        stance: (N, 4, 2) current stance.
        foot: (N,) swing foot.
        candidates: (N, M, 2) hypothesised footholds.
    """
    n = torch.arange(len(stance), device=stance.device)
    a = stance[n, (foot + 2) % 4][:, None, :].expand_as(candidates)
    b = stance[n, (foot + 3) % 4][:, None, :].expand_as(candidates)
    return inscribed_radius(candidates, a, b)


def new_hip_distance(
    robot: Robot, stance: torch.Tensor, heading: torch.Tensor, foot: torch.Tensor, candidates: torch.Tensor
) -> torch.Tensor:
    """(N, M) distance from each candidate to the swing foot's hip once the body stands on the new stance.

    The body centre after the step is the old centroid moved by a quarter of the foot's displacement.
    """
    n = torch.arange(len(stance), device=stance.device)
    old = stance[n, foot]  # (N, 2)
    centre = robot.centroid(stance)[:, None, :] + (candidates - old[:, None, :]) / 4  # (N, M, 2)
    hip = torch.as_tensor(HIPS, dtype=stance.dtype, device=stance.device)[foot]  # (N, 2)
    hip_map = hip[:, None, :] @ rotation(heading).transpose(1, 2)  # (N, 1, 2)
    return (candidates - centre - hip_map).norm(dim=-1)
