"""LADAR point clouds on disk and in memory: scenes of points with per-point classes, read from ``.npz``, ``.npy``
or ASCII / binary ``.ply`` files, and the AMN graphs built from them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from learch_torch.tasks.ladar.scene import CLASSES


def read_points(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(n, 3) float64 points and (n,) int64 classes (None when the file has none) of a ``.npz`` (``points``,
    optional ``labels``), ``.npy`` ((n, 3) or (n, 4) with the class last) or ``.ply`` (x, y, z vertex
    properties, optional integer ``label`` / ``class``).

    Raises:
        ValueError: an unknown suffix or a file without (n, 3) points (one line naming the file).
        FileNotFoundError: no such file.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"point cloud {p} does not exist")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        with np.load(p) as z:
            if "points" not in z:
                raise ValueError(f"{p}: an .npz point cloud needs an array 'points' (n, 3)")
            pts, lab = z["points"], (z["labels"] if "labels" in z else None)
    elif suffix == ".npy":
        arr = np.load(p, allow_pickle=False)
        if arr.ndim != 2 or arr.shape[1] not in (3, 4):
            raise ValueError(
                f"{p}: an .npy point cloud is (n, 3) or (n, 4) with the class last, got {arr.shape}"
            )
        pts, lab = arr[:, :3], (arr[:, 3] if arr.shape[1] == 4 else None)
    elif suffix == ".ply":
        pts, lab = _read_ply(p)
    else:
        raise ValueError(f"{p}: a point cloud is .npz, .npy or .ply, got {suffix!r}")
    pts = np.asarray(pts, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.isfinite(pts).all():
        raise ValueError(f"{p}: points must be a finite (n, 3) array, got shape {pts.shape}")
    if lab is not None:
        lab = np.asarray(lab).astype(np.int64)
        if lab.shape != (len(pts),) or (len(lab) and (lab.min() < 0 or lab.max() >= len(CLASSES))):
            raise ValueError(f"{p}: labels must be one class 0-{len(CLASSES) - 1} {CLASSES} per point")
    return pts, lab


def _read_ply(p: Path) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        import trimesh
    except ImportError:
        raise ImportError("reading .ply needs trimesh: pip install -e '.[ladar]'") from None
    cloud = trimesh.load(p, process=False)
    pts = np.asarray(getattr(cloud, "vertices", np.zeros((0, 3))))
    attrs = getattr(cloud, "metadata", {}).get("_ply_raw", {}).get("vertex", {}).get("data", None)
    names = (
        attrs.keys()
        if isinstance(attrs, dict)
        else (getattr(attrs, "dtype", None) and attrs.dtype.names) or ()
    )
    lab = None  # ASCII files give a dict of columns, binary ones a structured array
    for name in ("label", "class"):
        if name in names:
            lab = np.asarray(attrs[name]).reshape(-1)
    return pts, lab


def write_points(path: str | Path, points: np.ndarray, labels: np.ndarray | None = None) -> Path:
    """Write a scene as ``.npz`` (``points``, ``labels``) or an ASCII ``.ply`` (x y z [label])."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.suffix.lower() == ".ply":
        head = ["ply", "format ascii 1.0", f"element vertex {len(points)}"]
        head += [f"property float {c}" for c in "xyz"] + (
            ["property int label"] if labels is not None else []
        )
        cols = [points] if labels is None else [points, np.asarray(labels)[:, None]]
        body = np.column_stack(cols)
        fmt = ["%.6f"] * 3 + (["%d"] if labels is not None else [])
        np.savetxt(p, body, fmt=fmt, header="\n".join([*head, "end_header"]), comments="")
        return p
    np.savez_compressed(p, points=points, **({} if labels is None else {"labels": labels}))
    return p


def scene_files(root: str | Path, split: str) -> Sequence[Path]:
    """The scenes of ``split`` under a data root: ``ROOT/SPLIT/*.npz|*.npy|*.ply``, sorted by name."""
    d = Path(root) / split
    return (
        sorted(f for f in d.glob("*") if f.suffix.lower() in (".npz", ".npy", ".ply")) if d.is_dir() else []
    )
