"""Occupancy maps in the ROS ``map_server`` layout: an image plus a YAML file, and world metres to cells.

``MAP.yaml``::

    image: map.pgm          # relative to the YAML file's folder
    resolution: 0.05        # metres per cell (pixel)
    origin: [-1.0, -2.0, 0.0]   # [x, y, yaw] of the lower-left pixel's lower-left corner, in metres
    negate: 0               # 0: white is free; 1: black is free
    occupied_thresh: 0.65   # occupancy probability above which a pixel is an obstacle
    free_thresh: 0.196      # below which it is free (in between: unknown, not walkable here)

As ``map_server`` does (trinary mode), a pixel of value v (colour channels averaged) has occupancy probability
``p = (255 - v) / 255`` (``negate: 0``) or ``v / 255`` (``negate: 1``). Image row 0 is the top of the map, so a
point (x, y) in metres lies in column ``floor((x - x0) / res)`` and row ``H - 1 - floor((y - y0) / res)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from learch_torch.io.notes import note
from learch_torch.tasks.data_config import finite_positive

REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


@dataclass(frozen=True)
class RosMap:
    """A ROS occupancy map.

    Attributes:
        free: (H, W) bool walkable cells, row 0 at the top of the image (the highest y).
        resolution: metres per cell.
        origin: (x, y) metres of the lower-left corner of the lower-left pixel.
        path: the YAML file.
    """

    free: np.ndarray
    resolution: float
    origin: tuple[float, float]
    path: Path

    def cells(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) int64 (row, col) of (N, 2) points (x, y) in metres; points off the map get cells off it."""
        H = self.free.shape[0]
        col = np.floor((xy[:, 0] - self.origin[0]) / self.resolution)
        row = H - 1 - np.floor((xy[:, 1] - self.origin[1]) / self.resolution)
        return np.stack([row, col], axis=1).astype(np.int64)


def _load_yaml(path: Path) -> dict[str, Any]:
    import yaml

    if not path.is_file():
        raise FileNotFoundError(f"map file {path} does not exist (a ROS map_server YAML expected)")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]}); fix the file") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a mapping with keys {', '.join(REQUIRED)}")
    missing = [k for k in REQUIRED if k not in doc]
    if missing:
        raise ValueError(f"{path}: missing keys {missing}; a ROS map YAML has {', '.join(REQUIRED)}")
    return doc


def _fraction(doc: dict[str, Any], key: str, path: Path) -> float:
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1:
        raise ValueError(f"{path}: {key} must be a probability in [0, 1], got {v!r}")
    return float(v)


def _pixels(image: Path, yaml_path: Path) -> np.ndarray:
    if not image.is_file():
        raise FileNotFoundError(
            f"{yaml_path}: image {image} does not exist (a path relative to the YAML's folder)"
        )
    raw = cv2.imread(str(image), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.dtype != np.uint8:
        what = "is not a readable image" if raw is None else f"has {raw.dtype} pixels"
        raise ValueError(f"{yaml_path}: image {image} {what}; give an 8-bit PGM or PNG")
    if raw.ndim == 3:
        raw = raw[..., :3].mean(axis=2)
    return np.asarray(raw, dtype=np.float64)


def read_ros_map(path: str | Path) -> RosMap:
    """The map of a ROS ``map_server`` YAML file; unknown pixels count as obstacles (said as a note).

    Raises:
        FileNotFoundError, ValueError: one line naming the file and the key or value to fix.
    """
    path = Path(path)
    doc = _load_yaml(path)
    res = finite_positive(doc["resolution"], f"{path}: resolution", "metres per cell")
    origin = doc["origin"]
    ok = isinstance(origin, list) and len(origin) == 3
    if not ok or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in origin):
        raise ValueError(f"{path}: origin must be [x, y, yaw] (finite metres and radians), got {origin!r}")
    if origin[2] != 0:
        raise ValueError(f"{path}: origin yaw {origin[2]} is not supported; rotate the image and give yaw 0")
    if doc["negate"] not in (0, 1) or isinstance(doc["negate"], float):
        raise ValueError(f"{path}: negate must be 0 or 1, got {doc['negate']!r}")
    occ, fre = _fraction(doc, "occupied_thresh", path), _fraction(doc, "free_thresh", path)
    if fre > occ:
        raise ValueError(f"{path}: free_thresh {fre} must not exceed occupied_thresh {occ}")
    if doc.get("mode", "trinary") != "trinary":
        raise ValueError(
            f"{path}: mode {doc['mode']!r} is not supported; give mode: trinary (or leave it out)"
        )
    if not isinstance(doc["image"], str):
        raise ValueError(f"{path}: image must be a file name, got {doc['image']!r}")
    v = _pixels(path.parent / doc["image"], path)
    p = v / 255.0 if doc["negate"] else (255.0 - v) / 255.0
    free, unknown = p < fre, (p >= fre) & (p <= occ)
    if unknown.any():
        note(
            f"{path}: {int(unknown.sum())} unknown cells (between free_thresh and occupied_thresh) are obstacles"
        )
    if not free.any():
        raise ValueError(f"{path}: the map has no free cells (check negate and the thresholds)")
    return RosMap(free, res, (float(origin[0]), float(origin[1])), path)
