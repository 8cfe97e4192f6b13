"""Whether a query image is at the training images' scale: navigation's features are measured in pixels (the
Gaussian sigmas of its colour and texture bands), so a map at another ground resolution (metres per pixel)
gets costs the model never saw. Only the image size is known (no metres per pixel is recorded), so a much
larger or smaller image is noted, worded as what to check."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from learch_torch.tasks.navigation.folder import IMAGE_SUFFIXES

SCALE = 2.0
"""A query image whose side is more than this many times the training images' (or less than 1 / this) is noted."""


def image_side(path: Path) -> tuple[int, int] | None:
    """(rows, cols) of an image file, None when it is not an image OpenCV reads."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.suffix.lower() in IMAGE_SUFFIXES else None
    return None if img is None else (int(img.shape[0]), int(img.shape[1]))


def training_image_sizes(
    root: str | Path | None, generated_size: int, limit: int = 16
) -> list[tuple[int, int]]:
    """The (rows, cols) of the training images: those in ``root/train`` (at most ``limit`` read), or the
    generated maps' square side when there is no root. Empty when unknown (data moved)."""
    if root:
        files = sorted(p for p in (Path(str(root)) / "train").glob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
        return [s for s in (image_side(p) for p in files[:limit]) if s is not None]
    return [(generated_size, generated_size)]


def scale_note(
    train: list[tuple[int, int]], query: Mapping[str, Any], base_dir: Path | None = None
) -> str | None:
    """One line when a query's image is much larger or smaller than the ``train`` image sizes."""
    paths = [
        Path(base_dir) / str(v)
        if base_dir is not None and (Path(base_dir) / str(v)).is_file()
        else Path(str(v))
        for v in query.values()
        if isinstance(v, (str, Path)) and Path(str(v)).suffix.lower() in IMAGE_SUFFIXES
    ]
    sides = [(p, s) for p in paths if p.is_file() for s in [image_side(p)] if s is not None]
    if not sides or not train:
        return None
    typical = float(np.median([max(t) for t in train]))
    for path, side in sides:
        ratio = max(side) / typical
        if ratio > SCALE or ratio < 1 / SCALE:
            shown = sorted(set(train))
            sizes = (
                f"{shown[0][0]}x{shown[0][1]}" if len(shown) == 1 else f"about {typical:.0f} pixels a side"
            )
            return (
                f"{path.name} is {side[0]}x{side[1]} pixels, {ratio:.2g} times the side of the training images "
                f"({sizes}); the features are measured in pixels, so if its metres per pixel differ from the "
                "training images', resample it to theirs"
            )
    return None
