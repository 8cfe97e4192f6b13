"""The footstep data set on disk: ``ROOT/{train,val,test}/NAME.npy`` + ``NAME.json`` (+ ``NAME.expert.json``).

``NAME.npy`` is an (H, W) float32 height map in metres; ``NAME.json`` is::

    {"cell_size": 0.01,
     "sequences": [[{"stance": [[x, y], [x, y], [x, y], [x, y]], "heading": theta, "foot": k,
                     "chosen": [x, y]}, ...], ...]}

with x along columns and y along rows in metres from the centre of cell (0, 0); the stance lists the feet as
[left-hind, left-front, right-hind, right-front] (the crawl order), ``foot`` indexes that list and ``chosen``
is where the demonstrator put that foot. Generated sets also hold ``NAME.expert.json`` (the hidden expert's
parameters), which enables the regret and limit metrics; user data does without it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.tasks.common.files import read_json
from learch_torch.tasks.footstep.expert import ExpertParams


@dataclass(frozen=True)
class Step:
    """One demonstrated decision: ``stance`` (4, 2), ``heading`` (rad), swing ``foot``, ``chosen`` (2,)."""

    stance: np.ndarray
    heading: float
    foot: int
    chosen: np.ndarray


@dataclass(frozen=True)
class FootstepRecord:
    """One board with its demonstrated step sequences.

    Attributes:
        name: file stem.
        heights: (H, W) float32 heights (m).
        cell_size: metres per cell.
        sequences: lists of :class:`Step`, each a walk.
        expert: the hidden expert's parameters (generated data only).
    """

    name: str
    heights: np.ndarray
    cell_size: float
    sequences: list[list[Step]] = field(default_factory=list)
    expert: ExpertParams | None = None

    @property
    def num_steps(self) -> int:
        return sum(len(s) for s in self.sequences)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _point(value: Any, where: str, extent: tuple[float, float] | None) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{where} must be a point [x, y] in metres, got {value!r}")
    p = np.array([_number(v, where) for v in value])
    if extent is not None and not (0 <= p[0] <= extent[0] and 0 <= p[1] <= extent[1]):
        raise ValueError(
            f"{where} {p.tolist()} lies off the map (x in [0, {extent[0]:g}], y in [0, {extent[1]:g}] m)"
        )
    return p


def check_heights(heights: Any, where: str) -> np.ndarray:
    """(H, W) float32 finite heights, or a ``ValueError`` naming ``where``."""
    arr = np.asarray(heights)
    if arr.ndim != 2 or min(arr.shape) < 2 or arr.dtype.kind not in "fiu":
        raise ValueError(
            f"{where}: heights must be a 2-D numeric array (H, W) in metres, got {arr.dtype} {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: heights hold NaN or inf")
    return arr.astype(np.float32)


def map_extent(shape: tuple[int, int], cell_size: float) -> tuple[float, float]:
    """(x_max, y_max) in metres of a map of ``shape`` (H, W): the centres of its last column and row."""
    return (shape[1] - 1) * cell_size, (shape[0] - 1) * cell_size


def check_step(doc: Any, where: str, extent: tuple[float, float] | None) -> Step:
    """Validate one step record (see the module docstring) and return it as a :class:`Step`."""
    if not isinstance(doc, dict):
        raise ValueError(
            f'{where} must be {{"stance", "heading", "foot", "chosen"}}, got {type(doc).__name__}'
        )
    missing = {"stance", "heading", "foot", "chosen"} - set(doc)
    if missing:
        raise ValueError(f"{where} lacks {sorted(missing)}")
    stance = doc["stance"]
    if not isinstance(stance, (list, tuple)) or len(stance) != 4:
        got = len(stance) if isinstance(stance, (list, tuple)) else repr(stance)
        raise ValueError(
            f"{where} stance must be four points [[x, y], ...] as [left-hind, left-front, right-hind, "
            f"right-front], got {got}"
        )
    feet = np.stack([_point(p, f"{where} stance[{j}]", extent) for j, p in enumerate(stance)])
    foot = doc["foot"]
    if isinstance(foot, bool) or not isinstance(foot, int) or not 0 <= foot < 4:
        raise ValueError(f"{where} foot must be an index 0-3 into the stance, got {foot!r}")
    return Step(
        feet,
        _number(doc["heading"], f"{where} heading"),
        int(foot),
        _point(doc["chosen"], f"{where} chosen", extent),
    )


def read_board_files(npy: Path, what: str) -> tuple[Path, Any, np.ndarray]:
    """``(NAME.json, its parsed JSON, the checked (H, W) heights of NAME.npy)`` of a board; ``what`` names the
    JSON file's content in the error when it is missing."""
    meta = npy.with_suffix(".json")
    doc = read_json(meta, f"{npy} has no {what} file {meta.name}")
    try:
        heights = check_heights(np.load(npy, allow_pickle=False), str(npy))
    except (OSError, EOFError) as exc:  # truncated or not a .npy file
        raise ValueError(f"{npy}: not a readable .npy height map ({exc})") from None
    return meta, doc, heights


def read_record(npy: Path, cell_size: float | None = None) -> FootstepRecord:
    """One board: ``NAME.npy`` with ``NAME.json`` (and ``NAME.expert.json`` when present).

    Args:
        npy: the height file.
        cell_size: the cell size the task expects; a file with another one is an error (None: accept any).
    """
    meta, doc, heights = read_board_files(npy, "demonstrations")
    if not isinstance(doc, dict) or "cell_size" not in doc or not isinstance(doc.get("sequences"), list):
        raise ValueError(f'{meta}: expected {{"cell_size": metres, "sequences": [[step, ...], ...]}}')
    cs = _number(doc["cell_size"], f"{meta} cell_size")
    if cs <= 0:
        raise ValueError(f"{meta} cell_size must be > 0, got {cs!r}")
    if cell_size is not None and not math.isclose(cs, cell_size, rel_tol=1e-6):
        raise ValueError(f"{meta} cell_size {cs:g} differs from task.cell_size {cell_size:g}")
    if not doc["sequences"] or not all(isinstance(s, list) and s for s in doc["sequences"]):
        raise ValueError(f"{meta}: sequences must be a non-empty list of non-empty step lists")
    extent = map_extent(heights.shape, cs)
    sequences = [
        [check_step(st, f"{meta} sequence {i} step {j}", extent) for j, st in enumerate(seq)]
        for i, seq in enumerate(doc["sequences"])
    ]
    expert = None
    hidden = npy.with_suffix(".expert.json")
    if hidden.is_file():
        expert = ExpertParams.from_dict(read_json(hidden, f"{hidden} does not exist"), str(hidden))
    return FootstepRecord(npy.stem, heights, cs, sequences, expert)


def read_split(root: str | Path, split: str, cell_size: float | None = None) -> list[FootstepRecord]:
    """All boards of one split, sorted by name."""
    folder = Path(root) / split
    if not folder.is_dir():
        raise FileNotFoundError(
            f"{folder} does not exist: a footstep data root holds train/ and val/ (and optionally test/) folders"
        )
    records = [
        read_record(p, cell_size) for p in sorted(folder.glob("*.npy")) if not p.name.endswith(".cost.npy")
    ]
    if not records:
        raise ValueError(f"{folder} holds no NAME.npy + NAME.json pairs")
    return records


def step_doc(step: Step) -> dict[str, Any]:
    """The JSON record of a step."""
    return {
        "stance": np.asarray(step.stance, dtype=float).round(6).tolist(),
        "heading": round(float(step.heading), 6),
        "foot": int(step.foot),
        "chosen": np.asarray(step.chosen, dtype=float).round(6).tolist(),
    }


def write_split(root: str | Path, split: str, records: Sequence[FootstepRecord]) -> Path:
    """Write boards in the folder format (the hidden expert too, when known); returns the split folder."""
    folder = Path(root) / split
    folder.mkdir(parents=True, exist_ok=True)
    for rec in records:
        np.save(folder / f"{rec.name}.npy", np.asarray(rec.heights, dtype=np.float32))
        doc = {"cell_size": rec.cell_size, "sequences": [[step_doc(s) for s in seq] for seq in rec.sequences]}
        (folder / f"{rec.name}.json").write_text(json.dumps(doc))
        if rec.expert is not None:
            (folder / f"{rec.name}.expert.json").write_text(json.dumps(rec.expert.to_dict()))
    return folder


class FootstepFolder:
    """The :class:`~learch_torch.core.task.DataFormat` of the footstep task (the functions above as an object).

    Args:
        cell_size: the cell size the task expects (None: any).
    """

    def __init__(self, cell_size: float | None = None) -> None:
        self.cell_size = cell_size

    def read_split(self, root: str | Path, split: str) -> list[FootstepRecord]:
        return read_split(root, split, self.cell_size)

    def write_split(self, root: str | Path, split: str, records: Sequence[FootstepRecord]) -> Path:
        return write_split(root, split, records)
