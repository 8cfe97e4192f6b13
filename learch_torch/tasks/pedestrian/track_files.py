"""Pedestrian trajectory files in metres: the text layout of public pedestrian data sets and jupedsim's SQLite.

Text: one sample a line, ``frame id x y`` (whitespace or comma separated; blank lines and ``#`` comments
skipped), positions in metres, the frame rate given by the user. jupedsim: the SQLite file its
``SqliteTrajectoryWriter`` writes (table ``trajectory_data(frame, id, pos_x, pos_y, ori_x, ori_y)``, the frame
rate in ``metadata`` under ``fps``); read with the standard library, jupedsim need not be installed.
"""

from __future__ import annotations

import math
import re
import sqlite3
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SQLITE_MAGIC = b"SQLite format 3\x00"
_SEP = re.compile(r"[,\s]+")


@dataclass(frozen=True)
class Samples:
    """The samples of one trajectory file, sorted by person then frame.

    Attributes:
        frame: (N,) float64 frame numbers.
        person: (N,) int64 person ids.
        xy: (N, 2) float64 positions in metres.
        line: (N,) int64 line of each sample in the file (text), or the row (jupedsim).
        fps: frames per second (the file's for jupedsim, the user's for text; None: not given).
        path: the file.
        text: a text file (``line`` counts lines), else jupedsim's (``line`` is the row id).
    """

    frame: np.ndarray
    person: np.ndarray
    xy: np.ndarray
    line: np.ndarray
    fps: float | None
    path: Path
    text: bool = True

    def where(self, k: int) -> str:
        """``FILE line L`` (text) or ``FILE row L`` (jupedsim) of sample ``k``."""
        return f"{self.path} {self.unit} {int(self.line[k])}"

    @property
    def unit(self) -> str:
        """What ``line`` counts: ``line`` (text) or ``row`` (jupedsim's trajectory_data)."""
        return "line" if self.text else "row"


def _sorted(cols: np.ndarray, fps: float | None, path: Path, text: bool) -> Samples:
    """Samples of (N, 5) ``frame, id, x, y, line`` columns, sorted by person, frame, then line."""
    order = np.lexsort((cols[:, 4], cols[:, 0], cols[:, 1]))
    c = cols[order]
    return Samples(c[:, 0], c[:, 1].astype(np.int64), c[:, 2:4], c[:, 4].astype(np.int64), fps, path, text)


def read_rows(path: str | Path, layout: str) -> np.ndarray:
    """(N, k + 1) float64: the k numbers of each line of a text file in ``layout`` (e.g. ``"frame id x y"``)
    and the line's number; a malformed line is a one-line ``ValueError`` naming the file and line."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist (a text file of '{layout}' lines expected)")
    k, rows = len(layout.split()), []
    for n, text in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), start=1):
        text = text.split("#", 1)[0].strip()
        if not text:
            continue
        try:
            vals = [float(v) for v in _SEP.split(text)]
        except ValueError:
            vals = []
        if len(vals) != k or not all(math.isfinite(v) for v in vals):
            raise ValueError(f"{path} line {n}: expected {k} numbers '{layout}' (metres), got {text[:60]!r}")
        if vals[layout.split().index("id")] % 1:
            raise ValueError(f"{path} line {n}: the person id must be an integer, got {text[:60]!r}")
        rows.append([*vals, n])
    if not rows:
        raise ValueError(f"{path}: no '{layout}' lines")
    return np.asarray(rows, dtype=np.float64)


def read_text(path: str | Path, fps: float | None) -> Samples:
    """The samples of a ``frame id x y`` text file; a malformed line is a one-line ``ValueError`` naming it."""
    return _sorted(read_rows(path, "frame id x y"), fps, Path(path), text=True)


def read_jupedsim(path: str | Path) -> Samples:
    """The samples of a jupedsim SQLite trajectory file (its frame rate from ``metadata``)."""
    path = Path(path)
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            rows = con.execute("SELECT frame, id, pos_x, pos_y, rowid FROM trajectory_data").fetchall()
            meta = dict(con.execute("SELECT key, value FROM metadata").fetchall())
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise ValueError(
            f"{path}: not a jupedsim trajectory file ({exc}); it needs tables trajectory_data and metadata"
        ) from None
    try:
        fps = float(meta["fps"])
    except (KeyError, ValueError):
        raise ValueError(f"{path}: metadata has no numeric fps (the frame rate jupedsim writes)") from None
    if not rows:
        raise ValueError(f"{path}: trajectory_data is empty")
    arr = np.asarray(rows, dtype=np.float64)
    if not np.isfinite(arr).all():
        k = int(np.argmax(~np.isfinite(arr).all(axis=1)))
        raise ValueError(f"{path} row {int(arr[k, 4])}: a position or frame is not a finite number")
    if (arr[:, 1] != np.round(arr[:, 1])).any():
        raise ValueError(f"{path}: trajectory_data ids must be integers")
    return _sorted(arr, fps, path, text=False)


def read_samples(path: str | Path, fps: float | None) -> Samples:
    """A jupedsim SQLite file (recognised by its header) or a text ``frame id x y`` file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"track file {path} does not exist")
    with path.open("rb") as fh:
        head = fh.read(16)
    if head == SQLITE_MAGIC:
        return read_jupedsim(path)
    if fps is None:
        raise ValueError(f"{path} is a text track file: give its frame rate, task.data.fps=FPS")
    return read_text(path, fps)
