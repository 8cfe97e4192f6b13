"""A scene of boxes from a URDF of the environment (a room, a kitchen, a work cell), read with the URDF parser
that ships with pytorch-kinematics.

Every link's pose is its parent's pose times its joint's ``origin`` (a joint that can move is taken at position
zero, with a note); a link's ``<collision>`` shapes are its obstacles (its ``<visual>`` shapes where it has no
collision shape, with a note). A ``<box>`` whose world rotation is a turn about the vertical becomes one
:class:`~learch_torch.chomp.scene.Box` exactly; every other shape (a tilted box, ``<cylinder>``, ``<sphere>``,
``<mesh>``) is placed as a trimesh and voxelised into boxes that hold it
(:func:`~learch_torch.chomp.mesh.placed_mesh_boxes`: conservative by about two voxels). Mesh files are found
from ``package://PKG/PATH`` (``PATH`` or ``PKG/PATH`` under the URDF's folder or one of its parents),
``file://PATH`` or a path relative to the URDF, in any format trimesh reads; URDF lengths are metres.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.chomp.mesh import placed_mesh_boxes
from learch_torch.chomp.scene import Box
from learch_torch.io.mesh_files import read_mesh
from learch_torch.io.notes import note

__all__ = ["urdf_boxes"]


def pose(xyz: Any, rpy: Any) -> np.ndarray:
    """(4, 4) the URDF pose ``origin xyz rpy``: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes), then the shift."""
    r, p, y = (float(v) for v in (rpy if rpy is not None else (0.0, 0.0, 0.0)))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = [float(v) for v in (xyz if xyz is not None else (0.0, 0.0, 0.0))]
    return T


def _origin(obj: Any) -> np.ndarray:
    o = getattr(obj, "origin", None)
    return np.eye(4) if o is None else pose(o.xyz, o.rpy)


def link_poses(robot: Any, where: Path) -> dict[str, np.ndarray]:
    """World pose (4, 4) of every link, the root link at the identity."""
    children: dict[str, list[Any]] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    root = robot.get_root()
    poses, todo, moving = {root: np.eye(4)}, [root], []
    while todo:
        link = todo.pop()
        for j in children.get(link, []):
            if j.type not in ("fixed", None):
                moving.append(j.name)
            poses[j.child] = poses[link] @ _origin(j)
            todo.append(j.child)
    if moving:
        note(
            f"{where}: joints {', '.join(moving[:4])}{' ...' if len(moving) > 4 else ''} can move: taken at position 0"
        )
    return poses


def mesh_file(filename: str, urdf: Path) -> Path:
    """The file a URDF ``<mesh filename=...>`` names (see the module docstring), or a one-line error."""
    if filename.startswith("file://"):
        candidates = [Path(filename[len("file://") :])]
    elif filename.startswith("package://"):
        pkg, _, rest = filename[len("package://") :].partition("/")
        candidates = [
            d / sub for d in (urdf.parent, *urdf.parent.parents) for sub in (Path(rest), Path(pkg) / rest)
        ]
    else:
        candidates = [urdf.parent / filename]
    for c in candidates:
        if c.is_file():
            return c
    raise ValueError(f"{urdf}: mesh {filename!r} not found (looked under {urdf.parent} and its parents)")


def _shape_mesh(geometry: Any, urdf: Path) -> Any:
    """A trimesh of a cylinder, sphere, box or mesh geometry, in its own frame."""
    import trimesh

    kind = type(geometry).__name__.lower()
    if kind == "box":
        return trimesh.creation.box(extents=[float(v) for v in geometry.size])
    if kind == "cylinder":
        return trimesh.creation.cylinder(
            radius=float(geometry.radius), height=float(geometry.length), sections=32
        )
    if kind == "sphere":
        return trimesh.creation.icosphere(subdivisions=2, radius=float(geometry.radius))
    if kind == "mesh":
        mesh = read_mesh(mesh_file(str(geometry.filename), urdf), None)
        scale = geometry.scale if geometry.scale is not None else (1.0, 1.0, 1.0)
        return mesh.copy().apply_scale(np.broadcast_to(np.asarray(scale, dtype=float), (3,)))
    raise ValueError(f"{urdf}: geometry {kind!r} is not a box, cylinder, sphere or mesh")


def _boxes_of(geometry: Any, T: np.ndarray, name: str, pitch: float, urdf: Path) -> list[Box]:
    if type(geometry).__name__ == "Box" and np.allclose(T[2, :3], [0.0, 0.0, 1.0], atol=1e-9):
        yaw = math.atan2(T[1, 0], T[0, 0])
        sx, sy, sz = (float(v) for v in geometry.size)
        x, y, z = (float(v) for v in T[:3, 3])
        return [Box(name, (x, y, z), (sx, sy, sz), yaw)]
    return placed_mesh_boxes(_shape_mesh(geometry, urdf), T, name, pitch, f"{urdf} ({name})")


def urdf_boxes(path: str | Path, pitch: float = 0.02) -> list[Box]:
    """The obstacles of an environment URDF as boxes (see the module docstring).

    Args:
        path: the ``.urdf`` file.
        pitch: voxel edge (m) of the shapes that are voxelised.
    """
    from pytorch_kinematics.urdf_parser_py.urdf import URDF

    path = Path(path)
    try:
        robot = URDF.from_xml_string(path.read_text())
    except Exception as err:  # the parser raises many kinds on bad XML or URDF
        raise ValueError(f"{path}: not a URDF the parser reads ({type(err).__name__}: {err})") from None
    poses = link_poses(robot, path)
    boxes: list[Box] = []
    visual_only = []
    for link in robot.links:
        shapes = list(link.collisions or [])
        if not shapes and link.visuals:
            shapes = list(link.visuals)
            visual_only.append(link.name)
        for k, shape in enumerate(shapes):
            if shape.geometry is None:
                continue
            name = f"{link.name}" + (f"[{k}]" if len(shapes) > 1 else "")
            boxes += _boxes_of(shape.geometry, poses[link.name] @ _origin(shape), name, pitch, path)
    if visual_only:
        note(
            f"{path}: links {', '.join(visual_only[:4])}{' ...' if len(visual_only) > 4 else ''} have no collision shape: their visual shapes are the obstacles"
        )
    if not boxes:
        raise ValueError(f"{path}: no link has a collision or visual shape: the scene would be empty")
    return boxes
