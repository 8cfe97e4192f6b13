"""The pedestrian user data format: ``DIR/{train,val,test}/NAME.png`` occupancy map + ``NAME.json`` tracks.

``NAME.png``: 8-bit grayscale (or RGB, averaged) occupancy map, black 0 = obstacle, white 255 = free (pixels
>= 128 count as free). ``NAME.json``: ``{"cell_size": 0.15, "tracks": [{"goal": [r, c], "cells": [[r, c], ...]},
...]}`` with every track on the map, on free cells, 8-connected and ending at its free goal.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from learch_torch.tasks.common.files import read_json
from learch_torch.tasks.data_config import finite_positive
from learch_torch.tasks.pedestrian.tracks import Track, check_track


@dataclass
class PedestrianRecord:
    """One floor plan with the tracks walked on it.

    Attributes:
        name: file stem.
        free: (H, W) bool walkable cells.
        cell_size: metres per cell.
        tracks: the people's tracks.
    """

    name: str
    free: np.ndarray
    cell_size: float
    tracks: list[Track]


def read_occupancy(path: str | Path) -> np.ndarray:
    """(H, W) bool free cells of an occupancy PNG (0 obstacle, 255 free; >= 128 counts as free)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"occupancy map {path} does not exist")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise ValueError(f"{path} is not a readable image (an 8-bit grayscale PNG expected)")
    if raw.dtype != np.uint8:
        raise ValueError(f"{path} has {raw.dtype} pixels; give an 8-bit occupancy PNG (0 obstacle, 255 free)")
    if raw.ndim == 3:
        raw = raw[..., :3].mean(axis=2)
    if raw.ndim != 2:
        raise ValueError(f"{path} has shape {raw.shape}; give a grayscale occupancy map")
    return np.asarray(raw) >= 128


def _cells(value: object, where: str, what: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "iu" and not (arr.dtype.kind == "f" and np.all(arr == np.round(arr))):
        raise ValueError(f"{where}: {what} must hold integer [row, col] pairs")
    return arr.astype(np.int64)


def read_record(png: Path) -> PedestrianRecord:
    """One map and its tracks; bad files raise ValueError/FileNotFoundError naming the file and track."""
    free = read_occupancy(png)
    meta = png.with_suffix(".json")
    doc = read_json(meta, f"{meta} is missing: each NAME.png needs NAME.json with cell_size and tracks")
    if not isinstance(doc, dict) or "tracks" not in doc or "cell_size" not in doc:
        raise ValueError(
            f'{meta}: expected {{"cell_size": 0.15, "tracks": [{{"goal": [r, c], "cells": ...}}]}}'
        )
    cs = finite_positive(doc["cell_size"], f"{meta}: cell_size", "metres")
    if not isinstance(doc["tracks"], list):
        raise ValueError(f"{meta}: tracks must be a list")
    tracks = []
    for i, t in enumerate(doc["tracks"]):
        where = f"{meta}: track {i}"
        if not isinstance(t, dict) or "goal" not in t or "cells" not in t:
            raise ValueError(f'{where}: expected {{"goal": [r, c], "cells": [[r, c], ...]}}')
        cells, goal = _cells(t["cells"], where, "cells"), _cells(t["goal"], where, "goal")
        check_track(cells, goal, free, where)
        tracks.append(Track(cells, goal))
    return PedestrianRecord(png.stem, free, cs, tracks)


def read_split(root: str | Path, split: str) -> list[PedestrianRecord]:
    """Every ``NAME.png`` + ``NAME.json`` of ``root/split`` (sorted by name)."""
    folder = Path(root) / split
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} does not exist; a pedestrian data folder has train/ val/ [test/]")
    pngs = sorted(folder.glob("*.png"))
    if not pngs:
        raise ValueError(f"{folder} holds no NAME.png occupancy maps")
    orphans = sorted(p for p in folder.glob("*.json") if not p.with_suffix(".png").is_file())
    if orphans:
        raise FileNotFoundError(
            f"{orphans[0]} has no {orphans[0].with_suffix('.png').name} next to it: add its occupancy map "
            "or remove the file"
        )
    return [read_record(p) for p in pngs]


def write_split(root: str | Path, split: str, records: Sequence[PedestrianRecord]) -> Path:
    """Write records as ``root/split/NAME.png`` + ``NAME.json``; returns the folder."""
    folder = Path(root) / split
    folder.mkdir(parents=True, exist_ok=True)
    for rec in records:
        cv2.imwrite(str(folder / f"{rec.name}.png"), np.where(rec.free, 255, 0).astype(np.uint8))
        doc = {
            "cell_size": rec.cell_size,
            "tracks": [{"goal": t.goal.tolist(), "cells": t.cells.tolist()} for t in rec.tracks],
        }
        (folder / f"{rec.name}.json").write_text(json.dumps(doc, separators=(",", ":")))
    return folder
