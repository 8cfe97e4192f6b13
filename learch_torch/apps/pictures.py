"""``learch-evaluate pictures=true``: one PNG per example of the split, demonstrated against learned plan over the
learned costs, drawn by the task (:class:`~learch_torch.core.task.HasPictures`, else its ``render``)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.task import HasPictures
from learch_torch.planning.elements import ElementPlan

__all__ = ["pictures_dir", "split_pictures", "write_pictures"]


def pictures_dir(checkpoint: str | Path, split: str) -> Path:
    """``RUN/pictures/SPLIT`` of the run the checkpoint belongs to (``RUN/checkpoints/X.pt``; a checkpoint
    elsewhere: ``pictures/SPLIT`` beside it)."""
    ck = Path(checkpoint).resolve().parent
    run = ck.parent if ck.name == "checkpoints" else ck
    return run / "pictures" / split


def _file_name(i: int, name: str) -> str:
    return f"{i:03d}_{re.sub(r'[^A-Za-z0-9_.-]+', '_', name).strip('_') or 'example'}.png"


def _draw(task: object, example: Example, costs: np.ndarray, plan: ElementPlan) -> np.ndarray:
    if isinstance(task, HasPictures):
        return task.draw(example, costs, plan)
    return task.render(example, costs, None, plan)  # type: ignore[attr-defined]


def write_pictures(
    task: object,
    examples: ExampleSet,
    costs: Sequence[np.ndarray],
    plans: Sequence[ElementPlan],
    out_dir: Path,
) -> list[Path]:
    """Write ``NNN_NAME.png`` per example into ``out_dir``; the files written (none when the task draws none).

    Raises:
        NotImplementedError: the task has no pictures (from its drawing).
        OSError: a file cannot be written.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for i, (ex, c, plan) in enumerate(zip(examples, costs, plans, strict=True)):
        img = np.asarray(_draw(task, ex, c, plan), np.uint8)
        target = out_dir / _file_name(i, ex.name)
        if not cv2.imwrite(str(target), np.ascontiguousarray(img[..., ::-1])):
            raise OSError(f"could not write {target}")
        written.append(target)
    return written


def split_pictures(
    task: object,
    examples: ExampleSet,
    costs: Sequence[np.ndarray],
    plans: Sequence[ElementPlan] | None,
    out_dir: Path,
) -> str:
    """:func:`write_pictures`, and the one ``note:`` line saying where they went (or that the task draws none)."""
    try:
        written = write_pictures(task, examples, costs, plans or [], out_dir)
    except NotImplementedError:
        return f"note: pictures=true: task {getattr(task, 'name', type(task).__name__)!r} draws no pictures"
    return f"note: pictures=true: {len(written)} pictures (demonstrated vs learned plan) in {out_dir}"
