"""Mesh files in any format trimesh reads, converted to metres and checked against a plausible size.

One reader for the grasp objects and the CHOMP scene obstacles: :func:`read_mesh` loads OBJ / STL / PLY / OFF /
GLB / GLTF (a GLB or GLTF is a scene: its parts are concatenated with their transforms applied, and a note says
so when it held several), scales it from the stated ``units`` (m, cm or mm) to metres with a note, and refuses
an unknown suffix, an unreadable file, an empty mesh, or one whose largest side in metres lies outside the
caller's plausible range, with a one-line error naming the file, its extent and the likely fix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from learch_torch.io.notes import note

__all__ = ["MESH_SUFFIXES", "UNITS", "check_extent", "check_units", "read_mesh"]

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def check_units(units: object, where: str) -> float:
    """The factor from ``units`` (``m``, ``cm`` or ``mm``; None means m) to metres; ``ValueError`` naming ``where``."""
    if units is None:
        return 1.0
    if not isinstance(units, str) or units not in UNITS:
        raise ValueError(f"{where}: units must be one of {list(UNITS)}, got {units!r}")
    return UNITS[units]


def _likely_units(largest_m: float, lo: float, hi: float) -> str | None:
    """The units (cm or mm) under which a mesh read as metres would be plausible, if any."""
    for name in ("mm", "cm"):
        if lo <= largest_m * UNITS[name] <= hi:
            return name
    return None


def check_extent(path: str | Path, extent: np.ndarray, plausible: tuple[float, float], what: str) -> None:
    """One-line ``ValueError`` unless the largest side of ``extent`` (m) lies in ``plausible``.

    Args:
        path: the file (named in the message).
        extent: (3,) side lengths in metres, after the units conversion.
        plausible: (lowest, highest) largest side in metres.
        what: what the mesh is (``a grasp object``), for the message.
    """
    lo, hi = plausible
    largest = float(np.max(extent))
    if lo <= largest <= hi:
        return
    guess = _likely_units(largest, lo, hi) if largest > hi else None
    if guess is not None:
        fix = f"are its units {guess}? give units: {guess}"
    elif largest > hi:
        fix = "give its units (units: mm or cm) or scale it down"
    else:
        fix = "is it in metres? give units: m (the default), or scale it up"
    raise ValueError(
        f"{path}: the mesh is {largest:.4g} m across, outside {lo:g} to {hi:g} m for {what}: {fix}"
    )


def read_mesh(
    path: str | Path, units: object = None, plausible: tuple[float, float] | None = None, what: str = "a mesh"
) -> trimesh.Trimesh:
    """Read a mesh file as one triangle mesh in metres.

    Args:
        path: an existing file with one of :data:`MESH_SUFFIXES`.
        units: the file's length unit (``m``, ``cm``, ``mm``; None: m). Other than m, the mesh is scaled to metres
            with a note saying so.
        plausible: (lowest, highest) largest side in metres; None: not checked.
        what: what the mesh is, for the plausibility message.

    Returns:
        The mesh (a scene's parts concatenated, transforms applied), in metres.

    Raises:
        FileNotFoundError: no such file.
        ValueError: unknown suffix or units, an unreadable file, no faces, non-finite vertices, or an implausible
            size.
    """
    path = Path(path)
    factor = check_units(units, str(path))
    if not path.is_file():
        raise FileNotFoundError(f"mesh {path} does not exist")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ValueError(f"{path}: mesh files must be one of {list(MESH_SUFFIXES)}, got {path.suffix!r}")
    try:
        scene = trimesh.load_scene(str(path), process=True)
        mesh = scene.to_mesh()
    except Exception as exc:  # trimesh raises many types for bad files
        raise ValueError(f"{path}: not a readable mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{path}: the mesh has no faces")
    if not np.all(np.isfinite(mesh.vertices)):
        raise ValueError(f"{path}: the mesh has non-finite vertices")
    if len(scene.geometry) > 1:
        note(f"{path}: {len(scene.geometry)} parts joined into one mesh (their transforms applied)")
    if factor != 1.0:
        mesh.apply_scale(factor)
        note(f"{path}: scaled from {units} to metres (x {factor:g})")
    if plausible is not None:
        check_extent(path, np.ptp(mesh.vertices, axis=0), plausible, what)
    return mesh
