"""The footstep-heuristic data set on disk: ``ROOT/{train,val,test}/NAME.npy`` + ``NAME.json``.

``NAME.npy`` is an (H, W) float32 height map in metres, as the footstep task's (:mod:`learch_torch.tasks.footstep
.folder`: x along columns, y along rows, metres from the centre of cell (0, 0)); ``NAME.json`` is::

    {"cell_size": 0.01,
     "queries": [{"start": [x, y, heading], "goal": [x, y], "radius": 0.15}, ...]}

one planning query per entry (start body pose in m and rad, goal point in m, goal radius in m, 0.15 when left
out). The footstep planner's own optimal plan of each query is the demonstration; nothing else is needed. A
footstep-task file (``"sequences"`` instead of ``"queries"``) is read too: each walk becomes the query from its
first stance's body pose (the centre of the four feet, its heading) to its last stance's centre.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.tasks.footstep.folder import check_heights, check_step, map_extent, read_board_files
from learch_torch.tasks.footstep_heuristic.learning import Query

__all__ = [
    "HeuristicBoard",
    "HeuristicFolder",
    "check_heights",
    "check_query_doc",
    "query_doc",
    "read_board",
    "read_split",
    "write_split",
]


@dataclass(frozen=True)
class HeuristicBoard:
    """One board with its planning queries.

    Attributes:
        name: file stem (generated boards: ``SPLIT_i``).
        heights: (H, W) float32 heights (m).
        cell_size: metres per height cell.
        queries: the planning queries on it.
    """

    name: str
    heights: np.ndarray
    cell_size: float
    queries: list[Query] = field(default_factory=list)


def _numbers(value: Any, n: int, where: str, what: str) -> tuple[float, ...]:
    ok = isinstance(value, (list, tuple)) and len(value) == n
    ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value)
    if not ok:
        raise ValueError(f"{where} must be {what}, got {value!r}")
    return tuple(float(v) for v in value)


def check_query_doc(doc: Any, where: str, extent: tuple[float, float]) -> Query:
    """One ``{"start", "goal", "radius"}`` record as a :class:`Query`, or a one-line ``ValueError``."""
    if not isinstance(doc, dict) or not {"start", "goal"} <= set(doc):
        raise ValueError(f'{where} must be {{"start": [x, y, heading], "goal": [x, y]}}, got {doc!r}')
    unknown = sorted(set(doc) - {"start", "goal", "radius"})
    if unknown:
        raise ValueError(f"{where} has unknown keys {unknown}; a query has start, goal and radius")
    start = _numbers(doc["start"], 3, f"{where} start", "[x, y, heading] (m, m, rad)")
    goal = _numbers(doc["goal"], 2, f"{where} goal", "[x, y] (m)")
    for name, (x, y) in (("start", start[:2]), ("goal", goal)):
        if not (0 <= x <= extent[0] and 0 <= y <= extent[1]):
            raise ValueError(
                f"{where} {name} ({x:g}, {y:g}) lies off the map (x in [0, {extent[0]:g}], "
                f"y in [0, {extent[1]:g}] m)"
            )
    radius = doc.get("radius", 0.15)
    if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not 0 < radius < float("inf"):
        raise ValueError(f"{where} radius must be a finite number > 0 (m), got {radius!r}")
    if math.dist(start[:2], goal) <= radius:
        raise ValueError(
            f"{where} start ({start[0]:g}, {start[1]:g}) lies within the goal radius {radius:g} m of the goal: "
            "there is nothing to plan; move the start or the goal"
        )
    return Query(start, goal, float(radius))  # type: ignore[arg-type]


def _walk_query(walk: Any, where: str, extent: tuple[float, float]) -> Query:
    """The query of a footstep-task walk: from its first stance's centre and heading to its last stance's."""
    if not isinstance(walk, list) or not walk:
        raise ValueError(f"{where} must be a non-empty list of steps")
    first = check_step(walk[0], f"{where} step 0", extent)
    last = check_step(walk[-1], f"{where} step {len(walk) - 1}", extent)
    end = last.stance.copy()
    end[last.foot] = last.chosen
    x, y = first.stance.mean(0)
    return Query((float(x), float(y), float(first.heading)), tuple(map(float, end.mean(0))))  # type: ignore[arg-type]


def read_board(npy: Path) -> HeuristicBoard:
    """One board: ``NAME.npy`` with ``NAME.json`` (queries, or a footstep task's sequences)."""
    meta, doc, heights = read_board_files(npy, "queries")
    if not isinstance(doc, dict) or "cell_size" not in doc or not ({"queries", "sequences"} & set(doc)):
        raise ValueError(f'{meta}: expected {{"cell_size": metres, "queries": [{{"start", "goal"}}, ...]}}')
    cs = doc["cell_size"]
    if isinstance(cs, bool) or not isinstance(cs, (int, float)) or not cs > 0:
        raise ValueError(f"{meta} cell_size must be a number > 0 (m), got {cs!r}")
    extent = map_extent(heights.shape, float(cs))
    if "queries" in doc:
        if not isinstance(doc["queries"], list) or not doc["queries"]:
            raise ValueError(f"{meta}: queries must be a non-empty list of {{start, goal}} records")
        queries = [check_query_doc(q, f"{meta} query {i}", extent) for i, q in enumerate(doc["queries"])]
    else:
        if not isinstance(doc["sequences"], list) or not doc["sequences"]:
            raise ValueError(f"{meta}: sequences must be a non-empty list of walks")
        queries = [_walk_query(w, f"{meta} sequence {i}", extent) for i, w in enumerate(doc["sequences"])]
    return HeuristicBoard(npy.stem, heights, float(cs), queries)


def read_split(root: str | Path, split: str) -> list[HeuristicBoard]:
    """All boards of one split, sorted by name."""
    folder = Path(root) / split
    if not folder.is_dir():
        raise FileNotFoundError(
            f"{folder} does not exist: a footstep-heuristic data root holds train/ and val/ (and optionally "
            "test/) folders of NAME.npy + NAME.json"
        )
    boards = [read_board(p) for p in sorted(folder.glob("*.npy")) if not p.name.endswith(".cost.npy")]
    if not boards:
        raise ValueError(f"{folder} holds no NAME.npy + NAME.json pairs")
    return boards


def query_doc(q: Query) -> dict[str, Any]:
    """The JSON record of a query."""
    return {
        "start": [round(float(v), 6) for v in q.start],
        "goal": [round(float(v), 6) for v in q.goal],
        "radius": float(q.radius),
    }


def write_split(root: str | Path, split: str, boards: Sequence[HeuristicBoard]) -> Path:
    """Write boards in the folder format; returns the split folder."""
    folder = Path(root) / split
    folder.mkdir(parents=True, exist_ok=True)
    for b in boards:
        np.save(folder / f"{b.name}.npy", np.asarray(b.heights, dtype=np.float32))
        doc = {"cell_size": b.cell_size, "queries": [query_doc(q) for q in b.queries]}
        (folder / f"{b.name}.json").write_text(json.dumps(doc))
    return folder


class HeuristicFolder:
    """The :class:`~learch_torch.core.task.DataFormat` of the footstep-heuristic task."""

    def read_split(self, root: str | Path, split: str) -> list[HeuristicBoard]:
        return read_split(root, split)

    def write_split(self, root: str | Path, split: str, records: Sequence[HeuristicBoard]) -> Path:
        return write_split(root, split, records)
