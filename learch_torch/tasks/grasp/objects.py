"""Objects to grasp: meshes from files (OBJ / STL / PLY / OFF / GLB through trimesh), a generator of varied objects, and their
signed distance grids (the arm's machinery, :mod:`learch_torch.chomp.sdf`) queried batched in torch.

An object is one or more watertight *parts* whose union is the solid (a mug is a cylinder and a torus handle):
their concatenation is voxelised (surface voxels by subdivision, the enclosed voxels by ``fill``) onto a grid of
voxel edge h whose centres sit at integer multiples of h, and the field is the difference of two
Euclidean distance transforms (:func:`learch_torch.chomp.sdf.signed_distance_grid`). Surface voxels count as
occupied, which moves the zero level about 0.6 h outwards; :class:`ObjectField` adds that
bias (measured on spheres and boxes, see tests/test_grasp_objects.py).

The object centre is the centre of the axis-aligned bounding box of the mesh (defined for any mesh).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import trimesh
from torch import Tensor

from learch_torch.chomp.sdf import SignedDistanceField, signed_distance_grid
from learch_torch.io.mesh_files import MESH_SUFFIXES, check_extent, read_mesh

__all__ = [
    "KINDS",
    "MESH_SUFFIXES",
    "PLAUSIBLE_SIZE",
    "GraspObject",
    "ObjectField",
    "generate_object",
    "load_mesh",
]

PLAUSIBLE_SIZE = (0.01, 0.5)  # largest side of a grasp object, m
KINDS = ("box", "cylinder", "sphere", "cone", "torus", "bottle", "mug", "L", "T", "hull")


@dataclass
class GraspObject:
    """A solid as the union of watertight parts.

    Attributes:
        name: for logs and pictures.
        parts: the watertight meshes whose union is the object (metres, the object's frame).
        source: the file it came from (None for generated objects).
    """

    name: str
    parts: list[trimesh.Trimesh]
    source: str | None = None
    _mesh: trimesh.Trimesh | None = field(default=None, repr=False)

    @property
    def mesh(self) -> trimesh.Trimesh:
        """All parts in one mesh (for pictures and files)."""
        if self._mesh is None:
            self._mesh = trimesh.util.concatenate(self.parts) if len(self.parts) > 1 else self.parts[0]
        return self._mesh

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds."""
        return np.asarray(self.mesh.bounds, dtype=np.float64)

    @property
    def center(self) -> np.ndarray:
        """(3,) centre of the bounding box."""
        return self.bounds.mean(0)

    @property
    def radius(self) -> float:
        """Radius of the bounding sphere about :attr:`center` (the torque scale of the grasp quality)."""
        return float(np.linalg.norm(self.mesh.vertices - self.center, axis=1).max())


def load_mesh(path: str | Path, units: object = None) -> GraspObject:
    """Read a mesh file (any of :data:`MESH_SUFFIXES`, see :func:`learch_torch.io.mesh_files.read_mesh`) as a
    one-part :class:`GraspObject` in metres.

    ``units`` (``m``, ``cm``, ``mm``; None: m) is the file's length unit; the mesh is scaled to metres with a
    note, and its largest side must then lie in :data:`PLAUSIBLE_SIZE` (a mesh in mm read as metres is refused
    with the fix). A mesh that is not watertight is repaired with ``trimesh.repair.fill_holes`` where it can be;
    otherwise a warning says so and the solid is what voxelising its surface and filling the enclosed voxels
    gives (holes narrower than a voxel are closed; wider ones leave a thin shell).

    Raises:
        FileNotFoundError: no such file.
        ValueError: an unknown suffix or units, an unreadable file, no faces, a degenerate (flat) mesh, or an
            implausible size.
    """
    path = Path(path)
    loaded = read_mesh(path, units)
    extent = np.ptp(loaded.vertices, axis=0)
    if extent.min() <= 1e-6:
        raise ValueError(f"{path}: the mesh is degenerate (extent {extent.tolist()} m); a solid is needed")
    check_extent(path, extent, PLAUSIBLE_SIZE, "a grasp object (the hand spans about 0.3 m)")
    if not loaded.is_watertight:
        trimesh.repair.fill_holes(loaded)
        if not loaded.is_watertight:
            warnings.warn(
                f"{path}: the mesh is not watertight; its solid is taken as its voxelised surface with the "
                "enclosed voxels filled (holes wider than a voxel leave a thin shell)",
                stacklevel=2,
            )
    return GraspObject(path.stem, [loaded], source=str(path))


# ---------------------------------------------------------------------------------------------- generator
def _place(
    mesh: trimesh.Trimesh, xyz: Sequence[float] = (0, 0, 0), rot: np.ndarray | None = None
) -> trimesh.Trimesh:
    T = np.eye(4)
    if rot is not None:
        T[:3, :3] = rot
    T[:3, 3] = xyz
    mesh.apply_transform(T)
    return mesh


def _rx(a: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(a, [1, 0, 0])[:3, :3]


def generate_object(kind: str, rng: np.random.Generator, name: str | None = None) -> GraspObject:
    """A random object of one kind, sized for the Barrett hand (about 4-16 cm), centred near the origin.

    Args:
        kind: one of :data:`KINDS`.
        rng: the random generator (sizes, proportions).
        name: defaults to ``kind``.
    """
    u = rng.uniform
    if kind == "box":
        parts = [trimesh.creation.box(extents=[u(0.04, 0.10), u(0.04, 0.12), u(0.04, 0.14)])]
    elif kind == "cylinder":
        parts = [trimesh.creation.cylinder(radius=u(0.02, 0.045), height=u(0.06, 0.16), sections=32)]
    elif kind == "sphere":
        parts = [trimesh.creation.icosphere(subdivisions=3, radius=u(0.03, 0.055))]
    elif kind == "cone":
        h = u(0.07, 0.14)
        parts = [_place(trimesh.creation.cone(radius=u(0.03, 0.055), height=h, sections=32), (0, 0, -h / 2))]
    elif kind == "torus":
        parts = [trimesh.creation.torus(major_radius=u(0.035, 0.05), minor_radius=u(0.012, 0.02))]
    elif kind == "bottle":
        r, h = u(0.025, 0.04), u(0.08, 0.12)
        neck_r, neck_h = u(0.010, 0.015), u(0.03, 0.05)
        body = trimesh.creation.cylinder(radius=r, height=h, sections=32)
        shoulder = _place(trimesh.creation.cone(radius=r, height=0.6 * r, sections=32), (0, 0, h / 2 - 1e-3))
        neck = _place(
            trimesh.creation.cylinder(radius=neck_r, height=neck_h, sections=24), (0, 0, h / 2 + neck_h / 2)
        )
        parts = [body, shoulder, neck]
        for p in parts:
            p.apply_translation((0, 0, -neck_h / 2))
    elif kind == "mug":
        r, h = u(0.03, 0.045), u(0.07, 0.11)
        body = trimesh.creation.cylinder(radius=r, height=h, sections=32)
        R = u(0.018, 0.026)
        handle = _place(
            trimesh.creation.torus(major_radius=R, minor_radius=0.006, major_sections=24),
            (r, 0, 0),
            _rx(np.pi / 2),
        )
        parts = [body, handle]
    elif kind == "L":
        a, b, t = u(0.07, 0.12), u(0.05, 0.09), u(0.025, 0.04)
        w = u(0.03, 0.06)
        parts = [
            _place(trimesh.creation.box(extents=[a, w, t]), (a / 2 - t / 2, 0, 0)),
            _place(trimesh.creation.box(extents=[t, w, b]), (0, 0, b / 2 - t / 2)),
        ]
    elif kind == "T":
        a, b, t = u(0.08, 0.13), u(0.05, 0.09), u(0.025, 0.04)
        w = u(0.03, 0.06)
        parts = [
            _place(trimesh.creation.box(extents=[a, w, t]), (0, 0, b - t / 2)),
            _place(trimesh.creation.box(extents=[t, w, b]), (0, 0, b / 2 - t / 2)),
        ]
    elif kind == "hull":
        pts = rng.normal(size=(12, 3)) * rng.uniform(0.02, 0.04, size=3)
        parts = [trimesh.convex.convex_hull(pts)]
    else:
        raise ValueError(f"object kind must be one of {KINDS}, got {kind!r}")
    obj = GraspObject(name or kind, parts)
    c = obj.center
    for p in parts:
        p.apply_translation(-c)
    obj._mesh = None
    return obj


# ---------------------------------------------------------------------------------------------- field
class ObjectField:
    """Signed distance field of an object on a voxel grid, queried batched in torch.

    Args:
        obj: the object.
        voxel: voxel edge h (m).
        margin: free space kept around the object's bounding box (m).
        surface_bias: outward shift of the zero level, in voxels, added back to every value.
        device: where the field lives.

    Attributes:
        center: (3,) float64 tensor, the bounding-box centre.
        radius: bounding-sphere radius (m).
        sdf: the :class:`~learch_torch.chomp.sdf.SignedDistanceField`.
    """

    def __init__(
        self,
        obj: GraspObject,
        voxel: float = 0.004,
        margin: float = 0.04,
        surface_bias: float = 0.6,
        device: str | torch.device = "cpu",
    ) -> None:
        if not voxel > 0 or not margin >= 0:
            raise ValueError(f"voxel must be > 0 and margin >= 0, got {voxel}, {margin}")
        self.voxel, self.device = float(voxel), torch.device(device)
        lo, hi = obj.bounds
        k0 = np.floor((lo - margin) / voxel).astype(int)  # voxel centres at integer multiples of h
        k1 = np.ceil((hi + margin) / voxel).astype(int)
        shape = tuple(int(v) for v in k1 - k0 + 1)
        occ = np.zeros(shape, dtype=bool)
        for part in [obj.mesh]:  # the union of the parts, as a file of the object would hold it
            vox = part.voxelized(pitch=voxel).fill()
            idx = np.rint(np.asarray(vox.points) / voxel).astype(int) - k0
            keep = np.all((idx >= 0) & (idx < np.array(shape)), axis=1)
            occ[tuple(idx[keep].T)] = True
        if not occ.any():
            raise ValueError(f"object {obj.name!r} is smaller than a voxel ({voxel} m)")
        values = signed_distance_grid(occ, voxel) + surface_bias * voxel
        self.sdf = SignedDistanceField(values, (k0 - 0.5) * voxel, voxel).to(self.device)
        self.occupancy = occ
        self.center = torch.tensor(obj.center, dtype=torch.float64, device=self.device)
        self.radius = obj.radius
        self._tables: dict = {}

    def __call__(self, points: Tensor) -> tuple[Tensor, Tensor]:
        """Signed distance ``(...)`` and gradient ``(..., 3)`` at points ``(..., 3)``."""
        return self.sdf(points)

    def distance(self, points: Tensor) -> Tensor:
        """Signed distance only, ``(...)`` at ``(..., 3)``: the trilinear interpolant of the field's voxel values
        (equal to :meth:`__call__`'s value), outside the grid the value at the nearest grid point plus the
        distance to it; one ``grid_sample`` call for the controller's and the rays' many lookups."""
        key = (points.dtype, points.device)
        if key not in self._tables:
            vals = self.sdf.values.to(dtype=points.dtype, device=points.device)
            X, Y, Z = vals.shape
            top = torch.tensor([X - 1, Y - 1, Z - 1], dtype=points.dtype, device=points.device)
            # grid_sample reads (x, y, z) as (W, H, D): the field's (X, Y, Z) axes in reverse order
            self._tables[key] = (vals[None, None], self.sdf.lower.to(points), top, 2.0 / top.clamp(min=1))
        vol, lower, top, scale = self._tables[key]
        shape = points.shape[:-1]
        p = points.reshape(-1, 3)
        u = (p - lower) * (1.0 / self.voxel) - 0.5  # continuous voxel index, centres at integers
        uc = torch.minimum(torch.clamp(u, min=0.0), top)
        g = (uc * scale - 1.0).flip(-1).reshape(1, -1, 1, 1, 3)
        d = torch.nn.functional.grid_sample(
            vol, g, mode="bilinear", padding_mode="border", align_corners=True
        )
        d = d.reshape(-1) + (u - uc).norm(dim=1) * self.voxel
        return d.reshape(shape)
