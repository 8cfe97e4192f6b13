"""The navigation data set on disk: ``ROOT/{train,val,test}/NAME.png`` + ``NAME.json``.

``NAME.png`` is an RGB overhead image; ``NAME.json`` is ``{"paths": [[[row, col], ...], ...]}``, each path
8-connected inside the image. Optionally ``NAME.cost.npy`` holds the hidden (H, W) cost map of a generated
world, which enables the cost-ratio metric; user data does without it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class NavigationRecord:
    """One image with its demonstrations.

    Attributes:
        name: file stem.
        image: (H, W, 3) uint8 RGB.
        paths: list of (K, 2) int64 demonstrated paths.
        hidden_costs: (H, W) float64 ground-truth costs, if known.
    """

    name: str
    image: np.ndarray
    paths: list[np.ndarray]
    hidden_costs: np.ndarray | None = None


def read_image(path: str | Path) -> np.ndarray:
    """(H, W, 3) uint8 RGB image from a file, with a clear error when it cannot be read."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"image {path} does not exist")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{path} is not a readable image (PNG/JPEG expected)")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def check_path(path: object, shape: tuple[int, int], where: str) -> np.ndarray:
    """Validate a demonstrated path: a list of >= 2 [row, col] cells inside ``shape``, 8-connected."""
    arr = np.asarray(path)
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2 or arr.dtype.kind not in "iu":
        raise ValueError(f"{where}: a path must be a list of at least two [row, col] integer pairs")
    arr = arr.astype(np.int64)
    outside = (arr[:, 0] < 0) | (arr[:, 0] >= shape[0]) | (arr[:, 1] < 0) | (arr[:, 1] >= shape[1])
    if outside.any():
        k = int(np.argmax(outside))
        raise ValueError(f"{where}: cell {k} {arr[k].tolist()} lies outside the image of shape {shape}")
    steps = np.abs(np.diff(arr, axis=0)).max(axis=1)
    if np.any(steps > 1):
        k = int(np.argmax(steps > 1))
        raise ValueError(
            f"{where}: cells {k} {arr[k].tolist()} and {k + 1} {arr[k + 1].tolist()} are not neighbours; "
            "paths must be 8-connected"
        )
    return arr


def read_split(root: str | Path, split: str) -> list[NavigationRecord]:
    """All records of one split, sorted by name."""
    folder = Path(root) / split
    if not folder.is_dir():
        raise FileNotFoundError(
            f"{folder} does not exist: a navigation data root holds train/ and val/ (and optionally test/) folders"
        )
    records = []
    for png in sorted(folder.glob("*.png")):
        meta = png.with_suffix(".json")
        if not meta.is_file():
            raise FileNotFoundError(f"{png} has no demonstrations file {meta.name}")
        image = read_image(png)
        try:
            doc = json.loads(meta.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{meta}: invalid JSON ({exc})") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("paths"), list) or not doc["paths"]:
            raise ValueError(f'{meta}: expected {{"paths": [[[row, col], ...], ...]}} with at least one path')
        paths = [check_path(p, image.shape[:2], f"{meta} path {i}") for i, p in enumerate(doc["paths"])]
        cost_file = png.with_suffix(".cost.npy")
        hidden = np.load(cost_file).astype(np.float64) if cost_file.is_file() else None
        if hidden is not None and hidden.shape != image.shape[:2]:
            raise ValueError(f"{cost_file}: shape {hidden.shape} differs from the image's {image.shape[:2]}")
        records.append(NavigationRecord(png.stem, image, paths, hidden))
    if not records:
        raise ValueError(f"{folder} holds no NAME.png + NAME.json pairs")
    return records


def write_split(root: str | Path, split: str, records: list[NavigationRecord]) -> Path:
    """Write records in the folder format (hidden costs too, when present)."""
    folder = Path(root) / split
    folder.mkdir(parents=True, exist_ok=True)
    for rec in records:
        cv2.imwrite(str(folder / f"{rec.name}.png"), cv2.cvtColor(rec.image, cv2.COLOR_RGB2BGR))
        doc = {"paths": [np.asarray(p).tolist() for p in rec.paths]}
        (folder / f"{rec.name}.json").write_text(json.dumps(doc))
        if rec.hidden_costs is not None:
            np.save(folder / f"{rec.name}.cost.npy", rec.hidden_costs.astype(np.float32))
    return folder
