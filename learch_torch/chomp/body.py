"""Body model of an arm: spheres placed along straight segments fixed to its links (thesis 10.3.2).

The thesis models each link as a straight line discretised into 10 evenly spaced points. Here each point
also carries a radius, so that a point is clear of obstacles when its distance to the nearest obstacle
exceeds its radius (the sphere bound of 10.2.4). Points are ordered from the base out to the end effector:
the collision heuristic of 10.3.1 relies on that order.

A segment is either a row of ``spheres`` (the body is their union) or a ``capsule`` (every point within
``radius`` of the segment). The optimiser always works with spheres: a capsule's points get the radius
``sqrt(r^2 + (s/2)^2)`` (s the spacing of the points), the smallest for which their union covers the capsule,
while the dense check tests the capsule itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["BodySegment", "WAM_BODY", "SHAPES", "segments_from_config", "sample_segments"]

SHAPES = ("spheres", "capsule")


@dataclass(frozen=True)
class BodySegment:
    """A straight segment of body points fixed to one link.

    Attributes:
        link: name of the link frame the segment is attached to.
        start: segment start in link coordinates (m).
        end: segment end in link coordinates (m).
        radius: radius of each sphere (m), > 0.
        points: number of evenly spaced points from start to end (inclusive), >= 1. One point sits at
            ``start``.
        shape: ``"spheres"`` (the body is the spheres) or ``"capsule"`` (the body is the capsule of the
            segment; a capsule needs ``points >= 2`` unless its ends coincide).
    """

    link: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    points: int = 10
    shape: str = "spheres"

    def __post_init__(self) -> None:
        if len(self.start) != 3 or len(self.end) != 3:
            raise ValueError(f"segment on {self.link!r}: start and end need 3 coordinates")
        if not np.isfinite(self.radius) or self.radius <= 0:
            raise ValueError(f"segment on {self.link!r}: radius must be positive, got {self.radius}")
        if int(self.points) != self.points or self.points < 1:
            raise ValueError(
                f"segment on {self.link!r}: points must be a positive integer, got {self.points}"
            )
        if self.shape not in SHAPES:
            raise ValueError(f"segment on {self.link!r}: shape must be one of {SHAPES}, got {self.shape!r}")
        object.__setattr__(self, "start", tuple(float(v) for v in self.start))
        object.__setattr__(self, "end", tuple(float(v) for v in self.end))
        object.__setattr__(self, "points", int(self.points))
        if self.shape == "capsule" and self.points < 2 and self.length > 0:
            raise ValueError(f"segment on {self.link!r}: a capsule needs at least 2 points")

    @property
    def length(self) -> float:
        """Segment length (m)."""
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    @property
    def sphere_radius(self) -> float:
        """Radius of each of the optimiser's spheres: ``radius`` for spheres; for a capsule
        ``sqrt(r^2 + (s/2)^2)`` with s the spacing, so that the spheres cover the capsule."""
        if self.shape == "spheres" or self.points < 2:
            return self.radius
        spacing = self.length / (self.points - 1)
        return float(np.hypot(self.radius, spacing / 2))


# The WAM of data/urdf/wam.urdf: upper arm, forearm and hand, 10 points each as in the thesis, plus the
# shoulder and elbow housings. Link frames are those of the URDF (see its header). The body covers the URDF's
# collision geometry of the moving links: the upper-arm cylinder (r 0.06) and forearm cylinder (r 0.045) lie
# inside their capsules, the wrist sphere (r 0.05) inside the forearm capsule's end, and the hand capsule
# (r 0.065, from the wrist flange 6 cm below the hand frame) holds the link-7 flange and the hand's
# 0.1 x 0.08 x 0.18 m box, whose farthest edges are 0.064 m from its axis. Link 1 turns about its own axis and
# the base not at all, so they are left out (obstacles must keep clear of the base).
WAM_BODY: tuple[BodySegment, ...] = (
    BodySegment("wam/link2", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.10, 1),  # shoulder housing
    BodySegment("wam/link3", (0.0, 0.0, 0.0), (0.0, 0.0, 0.55), 0.06, 10, "capsule"),  # upper arm
    BodySegment("wam/link4", (-0.045, 0.0, 0.0), (-0.045, 0.0, 0.0), 0.075, 1),  # elbow housing
    BodySegment("wam/link5", (0.0, 0.0, 0.0), (0.0, 0.0, 0.3), 0.05, 10, "capsule"),  # forearm to the wrist
    BodySegment(
        "wam/hand", (0.0, 0.0, -0.06), (0.0, 0.0, 0.18), 0.065, 10, "capsule"
    ),  # flange, palm, fingers
)


def segments_from_config(entries: Sequence[Mapping] | None) -> tuple[BodySegment, ...]:
    """Build segments from plain mappings (as a Hydra config holds them); ``None`` gives ``WAM_BODY``.

    Args:
        entries: each with keys ``link``, ``start``, ``end``, ``radius`` and optionally ``points`` and
            ``shape`` (``spheres`` or ``capsule``).

    Returns:
        The segments, in the given order (base first).
    """
    if entries is None:
        return WAM_BODY
    out = []
    for i, e in enumerate(entries):
        missing = {"link", "start", "end", "radius"} - set(e)
        if missing:
            raise ValueError(f"body segment {i} lacks {sorted(missing)}")
        out.append(
            BodySegment(
                str(e["link"]),
                tuple(e["start"]),
                tuple(e["end"]),
                float(e["radius"]),
                int(e.get("points", 10)),
                str(e.get("shape", "spheres")),
            )
        )
    if not out:
        raise ValueError("the body needs at least one segment")
    return tuple(out)


def sample_segments(segments: Sequence[BodySegment]) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Points along each segment, base first.

    Args:
        segments: the body segments, ordered from the base out.

    Returns:
        ``(links, local, radii)``: the link name of each point (length P), the points in link coordinates
        ``(P, 3)`` and their radii ``(P,)`` (:attr:`BodySegment.sphere_radius`), both float64.
    """
    links: list[str] = []
    local, radii = [], []
    for s in segments:
        t = np.linspace(0.0, 1.0, s.points) if s.points > 1 else np.zeros(1)
        a, b = np.asarray(s.start), np.asarray(s.end)
        local.append(a[None] + t[:, None] * (b - a)[None])
        radii.append(np.full(s.points, s.sphere_radius))
        links.extend([s.link] * s.points)
    return links, np.concatenate(local, 0), np.concatenate(radii, 0)
