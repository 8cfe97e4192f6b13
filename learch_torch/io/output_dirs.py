"""Output folders that keep what an earlier run wrote there (no heavy imports: command-line tools that do not
otherwise load torch use it too)."""

from __future__ import annotations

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
