"""Trajectory files in metres over a ROS map -> the pedestrian task's records (``task.data.format=tracks``).

Each person's samples, in frame order, map to the cells holding them (:meth:`RosMap.cells`); a repeated frame
of one person, a point off the map and a point in an obstacle are dropped, repeated cells merged and gaps filled
with 8-connected steps (:func:`~learch_torch.tasks.pedestrian.tracks.connect_cells`). The goal is the track's
last cell, or the person's point of a goals file (``id x y`` lines in metres), which the track is extended to.
A track shorter than two cells, or whose filled gaps cross an obstacle, is dropped; one ``note:`` per file says
what was dropped. A single track file is split in order of each person's first frame: the first 60 % of the
people train, the next 20 % validate, the rest test; or give one file per split.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.core.splits import SPLITS
from learch_torch.io.notes import note
from learch_torch.tasks.data_config import check_keys, finite_positive
from learch_torch.tasks.pedestrian.folder import PedestrianRecord
from learch_torch.tasks.pedestrian.ros_map import RosMap, read_ros_map
from learch_torch.tasks.pedestrian.track_files import Samples, read_rows, read_samples
from learch_torch.tasks.pedestrian.tracks import Track, check_track, connect_cells

FRACTIONS = (0.6, 0.2)  # train, val of a single track file (the rest: test)


@dataclass(frozen=True)
class TrackSource:
    """Where ``task.data.format=tracks`` reads from.

    Args:
        tracks: a track file (split 60/20/20 by first frame) or ``{train: FILE, val: FILE[, test: FILE]}``.
        map: the ROS map YAML.
        fps: frame rate of text track files (jupedsim files carry theirs).
        goals: optional ``id x y`` file of each person's goal in metres (else: where their track ends).
    """

    tracks: str | Mapping[str, str]
    map: str
    fps: float | None = None
    goals: str | None = None

    @classmethod
    def from_config(cls, data: Mapping[str, Any]) -> TrackSource:
        """The source of ``task.data`` (``tracks``, ``map``, ``fps``, ``goals``), checked."""
        tracks, map_ = data.get("tracks"), data.get("map")
        if not tracks or not map_:
            raise ValueError("task.data.format=tracks needs task.data.tracks=FILE and task.data.map=MAP.yaml")
        if isinstance(tracks, Mapping):
            tracks = check_keys(tracks, SPLITS, "task.data.tracks")
            if "train" not in tracks or "val" not in tracks:
                raise ValueError("task.data.tracks as a mapping needs train and val files (test optional)")
        elif not isinstance(tracks, str):
            raise ValueError(f"task.data.tracks must be a file or {{train: FILE, val: FILE}}, got {tracks!r}")
        fps = data.get("fps")
        fps = None if fps is None else finite_positive(fps, "task.data.fps", "frames per second")
        return cls(tracks, str(map_), fps, data.get("goals"))


def read_goals(path: str | Path, rmap: RosMap) -> dict[int, np.ndarray]:
    """Each person's goal cell of an ``id x y`` file; a goal off the map or in an obstacle is an error."""
    rows = read_rows(path, "id x y")
    cells = rmap.cells(rows[:, 1:3])
    out = {}
    for (pid, *_, line), cell in zip(rows, cells, strict=True):
        if not _on_map(cell[None], rmap.free)[0] or not rmap.free[cell[0], cell[1]]:
            raise ValueError(
                f"{path} line {int(line)}: goal of person {int(pid)} is off the map or in an obstacle"
            )
        out[int(pid)] = cell
    return out


def _on_map(rc: np.ndarray, free: np.ndarray) -> np.ndarray:
    H, W = free.shape
    return (rc[:, 0] >= 0) & (rc[:, 0] < H) & (rc[:, 1] >= 0) & (rc[:, 1] < W)


def _extent(xy: np.ndarray) -> str:
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    return f"x [{lo[0]:.2f}, {hi[0]:.2f}] m, y [{lo[1]:.2f}, {hi[1]:.2f}] m"


def _person(
    s: Samples, idx: np.ndarray, rmap: RosMap, goal: np.ndarray | None, dropped: Counter
) -> Track | None:
    """The cell track of one person's samples ``idx`` (frame-sorted), or None (the reason counted)."""
    keep = np.r_[True, np.diff(s.frame[idx]) != 0]
    dropped["duplicate frames"] += int((~keep).sum())
    idx = idx[keep]
    rc = rmap.cells(s.xy[idx])
    on = _on_map(rc, rmap.free)
    if not on.any():
        H, W = rmap.free.shape
        ox, oy = rmap.origin
        cover = _extent(np.array([[ox, oy], [ox + W * rmap.resolution, oy + H * rmap.resolution]]))
        raise ValueError(
            f"{s.where(int(idx[0]))}: person {int(s.person[idx[0]])} lies entirely off the map ({_extent(s.xy[idx])}; "
            f"the map covers {cover}); check the map's origin and resolution and that positions are in metres"
        )
    free = np.zeros(len(rc), bool)
    free[on] = rmap.free[rc[on, 0], rc[on, 1]]
    dropped["points off the map"] += int((~on).sum())
    dropped["points in obstacles"] += int((on & ~free).sum())
    rc = rc[free]
    if goal is not None:
        rc = np.vstack([rc, goal[None]]) if len(rc) else rc
    if len(rc) == 0 or len(cells := connect_cells(rc)) < 2:
        dropped["tracks shorter than 2 cells"] += 1
        return None
    try:
        check_track(cells, cells[-1], rmap.free, "")
    except ValueError:
        dropped["tracks whose gaps cross an obstacle"] += 1
        return None
    return Track(cells, cells[-1].copy())


def cell_tracks(s: Samples, rmap: RosMap, goals: Mapping[int, np.ndarray] | None = None) -> list[Track]:
    """The 8-connected cell tracks of a file's people, in order of their first frame; one note on what was
    dropped."""
    starts = np.flatnonzero(np.r_[True, np.diff(s.person) != 0])
    groups = np.split(np.arange(len(s.person)), starts[1:])
    groups.sort(key=lambda g: (s.frame[g[0]], s.person[g[0]]))
    dropped: Counter = Counter()
    out = []
    for g in groups:
        track = _person(s, g, rmap, (goals or {}).get(int(s.person[g[0]])), dropped)
        if track is not None:
            out.append(track)
    said = ", ".join(f"{n} {what}" for what, n in dropped.items() if n)
    fps = f" at {s.fps:g} fps" if s.fps else ""
    if said:
        note(f"{s.path}: kept {len(out)} of {len(groups)} tracks{fps}; dropped {said}")
    if not out:
        raise ValueError(f"{s.path}: no usable track on the map {rmap.path} ({said or 'none read'})")
    return out


def read_track_records(src: TrackSource) -> dict[str, list[PedestrianRecord]]:
    """The records of every split: one floor plan (the map) with its tracks per split."""
    rmap = read_ros_map(src.map)
    goals = read_goals(src.goals, rmap) if src.goals else None
    files = dict(src.tracks) if isinstance(src.tracks, Mapping) else {"all": src.tracks}
    tracks = {k: cell_tracks(read_samples(f, src.fps), rmap, goals) for k, f in files.items()}
    if "all" in tracks:
        every = tracks.pop("all")
        if len(every) < 3:
            raise ValueError(
                f"{src.tracks}: {len(every)} usable tracks; a single file needs at least 3 to split"
            )
        n_train = max(1, round(FRACTIONS[0] * len(every)))
        n_val = max(1, round(FRACTIONS[1] * len(every)))
        parts = (every[:n_train], every[n_train : n_train + n_val], every[n_train + n_val :])
        tracks = dict(zip(SPLITS, parts, strict=True))
    name = Path(src.map).stem
    return {k: [PedestrianRecord(name, rmap.free, rmap.resolution, t)] for k, t in tracks.items() if t}
