"""The data splits every task has: ``train``, ``val`` and ``test``, and the one check a split name gets.

Tasks, their folder formats and the applications import :data:`SPLITS` from here, so the names and their order
(which seeds per-split random streams through ``SPLITS.index(split)``) are written once.
"""

from __future__ import annotations

__all__ = ["SPLITS", "check_split"]

SPLITS: tuple[str, str, str] = ("train", "val", "test")


def check_split(split: str) -> None:
    """Raise unless ``split`` names one of :data:`SPLITS`.

    Args:
        split: a split name from a caller (a config, the command line, a task method).

    Raises:
        ValueError: ``split must be one of ('train', 'val', 'test'), got 'NAME'``.
    """
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
