"""Output folders that keep what an earlier run wrote there, and the undoing of what a failed start left in one
(no heavy imports: command-line tools that do not otherwise load torch use it too)."""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path


def unused_dir(path: Path, holds: tuple[str, ...] = ()) -> Path:
    """``path``, or ``path-2`` (``-3``, ...) when ``path`` already holds an earlier run's output.

    A folder "holds" output when it contains any of the names in ``holds`` (any entry at all when ``holds`` is
    empty). Versioning instead of refusing suits tools whose default output folder is fixed: a second run keeps
    the first one's files and says where it wrote instead.
    """

    def taken(p: Path) -> bool:
        if not p.exists():
            return False
        if not p.is_dir():
            return True
        return any((p / n).exists() for n in holds) if holds else any(p.iterdir())

    if not taken(path):
        return path
    k = 2
    while taken(Path(f"{path}-{k}")):
        k += 1
    return Path(f"{path}-{k}")


HYDRA_FILES = frozenset({"config.yaml", "hydra.yaml", "overrides.yaml"})
"""What Hydra writes into ``RUN/.hydra`` before a tool starts."""


@dataclass
class RunDirBefore:
    """A run folder as it was before a tool started (:func:`before_run`), to undo what a failed start left."""

    path: Path
    created: Path | None  # the outermost folder the run will create (None: ``path`` exists)
    hydra_files: dict[str, bytes]  # RUN/.hydra/NAME -> bytes, for a folder that existed
    newest: int = 0  # the newest modification time (ns) of a file outside .hydra, for a folder that existed


def _newest(folder: Path) -> int:
    """The newest modification time (ns) of the files under ``folder`` outside its ``.hydra`` (0: none)."""
    hydra = folder / ".hydra"
    newest = 0
    for f in folder.rglob("*"):
        try:
            if f.is_file() and hydra not in f.parents:
                newest = max(newest, f.stat().st_mtime_ns)
        except OSError:  # removed or unreadable meanwhile: not this run's output
            continue
    return newest


def before_run(path: Path) -> RunDirBefore:
    """Note whether ``path`` and its parents exist, and what its ``.hydra`` holds."""
    path = Path(os.path.abspath(path))  # no ".." left: the folder Hydra will name
    created = None
    for p in (path, *path.parents):
        if p.exists():
            break
        created = p
    hydra = path / ".hydra"
    files = {f.name: f.read_bytes() for f in hydra.iterdir() if f.is_file()} if hydra.is_dir() else {}
    return RunDirBefore(path, created, files, _newest(path) if path.is_dir() else 0)


def _only_hydra(folder: Path) -> bool:
    """Whether ``folder`` holds nothing but a ``.hydra`` of Hydra's own files."""
    entries = list(folder.iterdir())
    hydra = folder / ".hydra"
    return all(e == hydra for e in entries) and (
        not hydra.exists() or (hydra.is_dir() and {f.name for f in hydra.iterdir()} <= HYDRA_FILES)
    )


def undo_failed_start(before: RunDirBefore) -> None:
    """After a tool failed: remove the run folder it created when it holds only Hydra's ``.hydra`` (and the empty
    parents it created); in a folder that existed, put back the ``.hydra`` files it had unless the run wrote
    something else there. Nothing else is touched. The tool must have run in ``before.path`` itself (the
    command line pins ``hydra.run.dir`` to it).

    Args:
        before: the folder before the run (:func:`before_run`).
    """
    path = before.path
    if not path.is_dir():
        return
    if before.created is not None:
        if _only_hydra(path):
            shutil.rmtree(path)
            created = before.created
            top = created if created is not None and (created == path or created in path.parents) else path
            for p in path.parents:
                if p == top.parent or not p.is_dir() or any(p.iterdir()):
                    break
                p.rmdir()
        return
    hydra = path / ".hydra"
    if hydra.is_dir() and _newest(path) <= before.newest:  # the run wrote nothing outside .hydra
        for name, data in before.hydra_files.items():
            (hydra / name).write_bytes(data)
        for f in hydra.iterdir():
            if f.name in HYDRA_FILES and f.name not in before.hydra_files:
                f.unlink()
        if not any(hydra.iterdir()):
            hydra.rmdir()
