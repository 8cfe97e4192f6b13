"""Meshes in a scene of boxes: a trimesh mesh voxelised, filled, dilated and cut into boxes.

The rest of the package (distance field, dense check, pictures) knows only boxes, so a mesh enters the scene as
the union of its voxels at ``pitch``: trimesh's surface voxelisation (every vertex of the mesh subdivided to
edges below ``pitch / 2``), filled inside, then dilated by one voxel. Every surface point lies within
``pitch / 2`` of a subdivided vertex, hence in the 3 x 3 x 3 block around that vertex's voxel, so the dilated
voxel solid contains the mesh: checks against it are conservative by at most about two voxels. Runs of voxels
along z, then equal runs side by side along y, are merged into one box each, to keep the box count small.

Any format trimesh reads (OBJ, STL, PLY, OFF, GLB / GLTF) in m, cm or mm (the ``units`` key) is read by
:func:`learch_torch.io.mesh_files.read_mesh`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from learch_torch.chomp.scene import Box
from learch_torch.io.mesh_files import check_extent, read_mesh

__all__ = ["PLAUSIBLE_SIZE", "mesh_boxes", "placed_mesh_boxes", "voxel_boxes"]

PLAUSIBLE_SIZE = (0.005, 5.0)  # largest side of a scene obstacle, m


def voxel_boxes(occupied: np.ndarray, origin: np.ndarray, pitch: float, name: str) -> list[Box]:
    """Cover a boolean voxel array with axis-aligned boxes (z-runs merged along y).

    Args:
        occupied: ``(X, Y, Z)`` bool.
        origin: world position of the centre of voxel (0, 0, 0).
        pitch: voxel edge (m).
        name: box name prefix.

    Returns:
        Boxes whose union is exactly the occupied voxels.
    """
    occ = np.asarray(occupied, dtype=bool)
    X, Y, Z = occ.shape
    runs: dict[tuple[int, int], list[tuple[int, int]]] = {}
    pad = np.zeros((X, Y, 1), dtype=bool)
    edges = np.diff(
        np.concatenate([pad, occ, pad], axis=2).astype(np.int8), axis=2
    )  # +1 run start, -1 run end
    for i, j, k in zip(*np.nonzero(edges == 1), strict=True):
        runs.setdefault((int(i), int(j)), []).append((int(k), -1))
    for i, j, k in zip(*np.nonzero(edges == -1), strict=True):
        lst = runs[(int(i), int(j))]
        for n, (k0, k1) in enumerate(lst):
            if k1 < 0:
                lst[n] = (k0, int(k))
                break
    boxes: list[Box] = []
    for i in range(X):
        open_runs: dict[tuple[int, int], int] = {}  # (k0, k1) -> first j of the current merge
        for j in range(Y + 1):
            here = set(runs.get((i, j), [])) if j < Y else set()
            for run, j0 in list(open_runs.items()):
                if run not in here:
                    k0, k1 = run
                    lo = origin + (np.array([i, j0, k0]) - 0.5) * pitch
                    hi = origin + (np.array([i + 1, j, k1]) - 0.5) * pitch
                    boxes.append(Box(f"{name}[{len(boxes)}]", tuple((lo + hi) / 2), tuple(hi - lo)))
                    del open_runs[run]
            for run in here:
                open_runs.setdefault(run, j)
    return boxes


def mesh_boxes(spec: Mapping, index: int = 0, base_dir: str | None = None) -> list[Box]:
    """Load a mesh with trimesh, place it, and return boxes that hold it.

    Args:
        spec: ``path`` (OBJ, STL, PLY, OFF, GLB or GLTF: see :func:`learch_torch.io.mesh_files.read_mesh`), and
            optionally ``name``, ``units`` (the file's length unit: m, the default, cm or mm; scaled to metres
            with a note), ``scale`` (a number or 3, after the units), ``position`` (m, where the mesh's origin
            goes), ``yaw`` (rad, about z) and ``pitch`` (voxel edge, m, default 0.02). The placed mesh's
            largest side must lie in :data:`PLAUSIBLE_SIZE`, else a one-line error suggests the units.
        index: position in the scene's mesh list (for default names).
        base_dir: directory for a relative ``path``.

    Returns:
        The boxes (see the module docstring).
    """
    if not isinstance(spec, Mapping) or "path" not in spec:
        raise ValueError(f"mesh {index} needs a path, got {spec!r}")
    unknown = set(spec) - {"path", "name", "scale", "position", "yaw", "pitch", "units"}
    if unknown:
        raise ValueError(f"mesh {index} has unknown keys {sorted(unknown)}")
    path = Path(str(spec["path"]))
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.is_file():
        raise ValueError(f"mesh file not found: {path}")
    name = str(spec.get("name", path.stem))
    pitch = float(spec.get("pitch", 0.02))
    if not math.isfinite(pitch) or pitch <= 0:
        raise ValueError(f"mesh {name!r}: pitch must be positive, got {pitch}")
    mesh = read_mesh(path, spec.get("units"))
    scale = np.broadcast_to(np.asarray(spec.get("scale", 1.0), dtype=float), (3,))
    yaw = float(spec.get("yaw", 0.0))
    T = np.diag([*scale, 1.0])
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    T = R @ T
    T[:3, 3] = np.asarray(spec.get("position", (0.0, 0.0, 0.0)), dtype=float)
    return placed_mesh_boxes(mesh, T, name, pitch, path)


def placed_mesh_boxes(mesh: Any, transform: np.ndarray, name: str, pitch: float, source: Any) -> list[Box]:
    """Boxes that hold ``mesh`` (a trimesh) placed by the 4 x 4 ``transform`` (see the module docstring).

    Args:
        mesh: the mesh in its own frame (metres).
        transform: (4, 4) its pose in the world.
        name: box name prefix (``mesh NAME[k]``).
        pitch: voxel edge (m).
        source: the file or part the mesh came from, for the size check's message.
    """
    mesh = mesh.copy()
    mesh.apply_transform(transform)
    check_extent(source, np.ptp(mesh.vertices, axis=0), PLAUSIBLE_SIZE, "a scene obstacle (after its scale)")
    vox = mesh.voxelized(pitch)
    if mesh.is_watertight:
        vox = vox.fill()
    occ = np.pad(np.asarray(vox.matrix, dtype=bool), 1)
    occ = ndimage.binary_dilation(occ, structure=np.ones((3, 3, 3), dtype=bool))
    origin = np.asarray(vox.transform)[:3, 3] - pitch  # centre of voxel (0, 0, 0) after the padding
    return voxel_boxes(occ, origin, pitch, f"mesh {name}")
