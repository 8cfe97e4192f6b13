"""Scenes from plain data and from files: a Hydra config, a YAML / JSON file of boxes and meshes, or a URDF.

A scene file holds a list of boxes, or a mapping ``{"boxes": [...], "meshes": [...]}``; meshes become boxes
through :func:`learch_torch.chomp.mesh.mesh_boxes`. The geometry itself (:class:`~learch_torch.chomp.scene.Box`,
:class:`~learch_torch.chomp.scene.Scene`) lives in :mod:`learch_torch.chomp.scene`, which imports neither this
module nor the mesh module, so they import one way: ``scene`` <- ``mesh`` <- ``urdf_scene`` <- ``scene_files``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path

import yaml

from learch_torch.chomp.mesh import mesh_boxes
from learch_torch.chomp.scene import Box, Scene
from learch_torch.chomp.urdf_scene import urdf_boxes

__all__ = ["scene_from_config", "load_scene"]


def _box(i: int, b: Mapping) -> Box:
    if not isinstance(b, Mapping):
        raise ValueError(f"box {i} must be a mapping with center and size, got {b!r}")
    unknown = set(b) - {"name", "center", "size", "yaw", "lower", "upper"}
    if unknown:
        raise ValueError(f"box {i} has unknown keys {sorted(unknown)}")
    name = str(b.get("name", f"box{i}"))
    try:
        if "lower" in b or "upper" in b:  # corners instead of centre and size
            if not {"lower", "upper"} <= set(b) or "center" in b or "size" in b:
                raise ValueError(f"box {name!r}: give either lower and upper, or center and size")
            lo, hi = [float(v) for v in b["lower"]], [float(v) for v in b["upper"]]
            center = tuple((u + v) / 2 for u, v in zip(lo, hi, strict=True))
            size = tuple(v - u for u, v in zip(lo, hi, strict=True))
        else:
            missing = {"center", "size"} - set(b)
            if missing:
                raise ValueError(f"box {name!r} lacks {sorted(missing)}")
            center, size = tuple(float(v) for v in b["center"]), tuple(float(v) for v in b["size"])
        return Box(name, center, size, float(b.get("yaw", 0.0)))
    except (TypeError, ValueError) as err:
        raise ValueError(f"box {i} ({name!r}): {err}") from None


def scene_from_config(boxes: Iterable[Mapping] | Mapping, base_dir: str | None = None) -> Scene:
    """Build a scene from plain data (a Hydra config, or a parsed YAML/JSON file).

    Args:
        boxes: a list of boxes, or a mapping ``{"boxes": [...], "meshes": [...]}``. A box has ``center`` and
            ``size`` (full side lengths, m) or ``lower`` and ``upper`` corners, and optionally ``name`` and
            ``yaw`` (rad). A mesh (see :func:`learch_torch.chomp.mesh.mesh_boxes`) has ``path`` (OBJ, STL, PLY,
            OFF, GLB or GLTF) and optionally ``name``, ``units`` (m, cm or mm), ``scale``, ``position``, ``yaw``
            and ``pitch``.
        base_dir: directory that relative mesh paths are read from.

    Returns:
        The scene.
    """
    meshes: list = []
    if isinstance(boxes, Mapping):
        unknown = set(boxes) - {"boxes", "meshes"}
        if unknown:
            raise ValueError(f"a scene has keys boxes and meshes, got unknown keys {sorted(unknown)}")
        meshes = list(boxes.get("meshes") or [])
        boxes = list(boxes.get("boxes") or [])
    out = [_box(i, b) for i, b in enumerate(boxes)]
    if meshes:
        for j, spec in enumerate(meshes):
            out.extend(mesh_boxes(spec, index=j, base_dir=base_dir))
    return Scene(tuple(out))


def load_scene(path: str) -> Scene:
    """Read a scene from a YAML or JSON file (a list of boxes, or ``{boxes: [...], meshes: [...]}``) or from a
    URDF of the environment (:func:`learch_torch.chomp.urdf_scene.urdf_boxes`).

    See :func:`scene_from_config` for the entries. Relative mesh paths are read from the file's directory.
    """
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"scene file not found: {file}")
    if file.suffix.lower() == ".urdf":
        return Scene(tuple(urdf_boxes(file)))
    text = file.read_text()
    try:
        data = json.loads(text) if file.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as err:
        raise ValueError(
            f"scene file {file} is not valid {file.suffix[1:].upper() or 'YAML'}: {err}"
        ) from None
    if not isinstance(data, (list, Mapping)):
        raise ValueError(f"scene file {file} must hold a list of boxes or a mapping with boxes/meshes")
    return scene_from_config(data, base_dir=str(file.parent))
