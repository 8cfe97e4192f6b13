"""Generated outdoor scenes and a simulated vehicle-mounted laser scanner (the LADAR data of thesis 7.4.2).

A scene is a trimesh mesh of rolling ground with buildings (boxes), trees (a trunk and a crown of overlapping
spheres) and shrubs (flattened spheres), every face carrying its class. :func:`scan` drives a scanner along a
straight vehicle path through the scene and casts rays on an azimuth x elevation grid at each pose (trimesh's ray
casting, Embree when ``embreex`` is installed): the first hit is kept (occlusion), with Gaussian range noise and
a maximum range. Labels are the class of the face each ray hit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

CLASSES = ("ground", "building", "tree", "shrub")


def _trimesh() -> Any:
    try:
        import rtree  # noqa: F401 - trimesh's ray casting needs its spatial index
        import trimesh
    except ImportError:
        raise ImportError("task=ladar needs trimesh and rtree: pip install -e '.[ladar]'") from None
    return trimesh


@dataclass(frozen=True)
class GeneratedScene:
    """``task.data.generated``: how scenes are generated and scanned.

    Args:
        seed: the seed of scene s is ``[seed, s]``.
        size: the scene is the square [-size/2, size/2]^2 (metres).
        buildings, trees, shrubs: object counts per scene.
        points: rays cast per scene (about this many points come back; misses and out-of-range are dropped).
        poses: scanner poses along the vehicle path.
        range_noise: standard deviation of the range noise (metres).
        max_range: the scanner's range (metres).
    """

    seed: int = 0
    size: float = 60.0
    buildings: int = 4
    trees: int = 10
    shrubs: int = 14
    points: int = 100000
    poses: int = 20
    range_noise: float = 0.02
    max_range: float = 40.0

    def __post_init__(self) -> None:
        for key in ("size", "max_range"):
            if not getattr(self, key) > 0:
                raise ValueError(f"{key} must be > 0, got {getattr(self, key)!r}")
        for key in ("buildings", "trees", "shrubs"):
            if not (isinstance(getattr(self, key), int) and getattr(self, key) >= 0):
                raise ValueError(f"{key} must be an integer >= 0, got {getattr(self, key)!r}")
        for key in ("points", "poses"):
            if not (isinstance(getattr(self, key), int) and getattr(self, key) >= 1):
                raise ValueError(f"{key} must be an integer >= 1, got {getattr(self, key)!r}")
        if not self.range_noise >= 0:
            raise ValueError(f"range_noise must be >= 0, got {self.range_noise!r}")


def ground_height(xy: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """(n,) height of the rolling ground at (n, 2) positions (a sum of two slow sinusoids of ``phase`` (4,))."""
    return 0.6 * np.sin(xy[:, 0] / 9.0 + phase[0]) * np.cos(xy[:, 1] / 11.0 + phase[1]) + 0.3 * np.sin(
        xy[:, 0] / 5.0 + xy[:, 1] / 7.0 + phase[2]
    )


def _ground(tm: Any, size: float, phase: np.ndarray, cells: int = 48) -> Any:
    g = np.linspace(-size / 2, size / 2, cells + 1)
    xx, yy = np.meshgrid(g, g, indexing="ij")
    xy = np.stack([xx.ravel(), yy.ravel()], 1)
    v = np.column_stack([xy, ground_height(xy, phase)])
    idx = np.arange((cells + 1) ** 2).reshape(cells + 1, cells + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return tm.Trimesh(v, faces, process=False)


def _place(rng: np.random.Generator, size: float, margin: float, keep_off_road: float) -> np.ndarray:
    """A random (x, y) inside the scene, at least ``keep_off_road`` from the vehicle path y = 0."""
    while True:
        p = rng.uniform(-size / 2 + margin, size / 2 - margin, 2)
        if abs(p[1]) >= keep_off_road:
            return p


def make_scene(gen: GeneratedScene, index: int) -> tuple[Any, np.ndarray]:
    """Scene ``index``: one mesh and its (F,) int64 face classes (indices into :data:`CLASSES`)."""
    tm = _trimesh()
    rng = np.random.default_rng([gen.seed, index])
    phase = rng.uniform(0, 2 * np.pi, 4)
    parts, labels = [_ground(tm, gen.size, phase)], [0]

    def base(p: np.ndarray) -> float:
        return float(ground_height(p[None], phase)[0])

    for _ in range(gen.buildings):
        p = _place(rng, gen.size, 8.0, 9.0)
        ext = rng.uniform([5.0, 5.0, 4.0], [12.0, 10.0, 10.0])
        box = tm.creation.box(extents=ext)
        box.apply_transform(tm.transformations.rotation_matrix(rng.uniform(0, np.pi), [0, 0, 1]))
        box.apply_translation([p[0], p[1], base(p) - 0.5 + ext[2] / 2])
        parts.append(box)
        labels.append(1)
    for _ in range(gen.trees):
        p = _place(rng, gen.size, 3.0, 4.0)
        h = rng.uniform(3.0, 6.0)
        trunk = tm.creation.cylinder(radius=rng.uniform(0.15, 0.3), height=h, sections=10)
        trunk.apply_translation([p[0], p[1], base(p) + h / 2 - 0.2])
        parts.append(trunk)
        labels.append(2)
        for _ in range(3):
            crown = tm.creation.icosphere(subdivisions=2, radius=rng.uniform(1.2, 2.2))
            crown.apply_translation([p[0], p[1], base(p) + h] + rng.normal(0, 0.6, 3))
            parts.append(crown)
            labels.append(2)
    for _ in range(gen.shrubs):
        p = _place(rng, gen.size, 2.0, 3.0)
        r = rng.uniform(0.4, 1.0)
        shrub = tm.creation.icosphere(subdivisions=2, radius=r)
        shrub.apply_scale([1.0, 1.0, rng.uniform(0.5, 0.8)])
        shrub.apply_translation([p[0], p[1], base(p) + 0.2 * r])
        parts.append(shrub)
        labels.append(3)
    faces = np.concatenate(
        [np.full(len(m.faces), lab, np.int64) for m, lab in zip(parts, labels, strict=True)]
    )
    return tm.util.concatenate(parts), faces


def scan(mesh: Any, face_class: np.ndarray, gen: GeneratedScene, index: int) -> tuple[np.ndarray, np.ndarray]:
    """Scan ``mesh`` from ``gen.poses`` poses along the path y = 0, z = ground + 2 m.

    Returns:
        (n, 3) float64 points and (n,) int64 classes; n <= ``gen.points``.
    """
    rng = np.random.default_rng([gen.seed, index, 1])
    per_pose = max(gen.points // gen.poses, 1)
    n_el = max(int(round(np.sqrt(per_pose / 8.0))), 1)
    n_az = max(per_pose // n_el, 1)
    az = np.linspace(0, 2 * np.pi, n_az, endpoint=False)
    el = np.deg2rad(np.linspace(-25.0, 15.0, n_el))
    a, e = np.meshgrid(az, el, indexing="ij")
    dirs = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], -1).reshape(-1, 3)
    xs = np.linspace(-gen.size * 0.4, gen.size * 0.4, gen.poses)
    origins = []
    for x in xs:
        origins.append(np.repeat(mesh.bounds[:1] * 0 + [[x, 0.0, 0.0]], len(dirs), 0))
    orig = np.concatenate(origins)
    orig[:, 2] = _ground_under(mesh, face_class, orig[:, :2]) + 2.0
    d = np.tile(dirs, (gen.poses, 1))
    d = d + rng.normal(0, 2e-3, d.shape)  # beam jitter
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    loc, ray, tri = mesh.ray.intersects_location(orig, d, multiple_hits=False)
    rng_ = np.linalg.norm(loc - orig[ray], axis=1)
    keep = rng_ <= gen.max_range
    loc, ray, tri, rng_ = loc[keep], ray[keep], tri[keep], rng_[keep]
    noisy = rng_ + rng.normal(0, gen.range_noise, len(rng_)) if gen.range_noise > 0 else rng_
    points = orig[ray] + d[ray] * noisy[:, None]
    return points, face_class[tri]


def _ground_under(mesh: Any, face_class: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(n,) the ground height under (n, 2) positions, from the ground faces' vertices (nearest vertex)."""
    from scipy.spatial import cKDTree

    verts = mesh.vertices[np.unique(mesh.faces[face_class == 0])]
    _, i = cKDTree(verts[:, :2]).query(xy)
    return verts[i, 2]


def generate_scene(gen: GeneratedScene, index: int) -> tuple[np.ndarray, np.ndarray]:
    """Scene ``index`` scanned: (n, 3) points and (n,) classes (indices into :data:`CLASSES`)."""
    mesh, faces = make_scene(gen, index)
    return scan(mesh, faces, gen, index)
