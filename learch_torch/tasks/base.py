"""What tasks share: generated-data split counts and a per-split record cache.

A task's generated data is a dataclass with ``num_train``, ``num_val``, ``num_test`` and ``seed`` among its
fields; :class:`GeneratedSplits` gives it ``count(split)``. A task that reads its records from ``data.root`` or
generates them derives from :class:`CachedRecords` and writes only how one split is read (default: its data
format's ``read_split``) and generated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Generic, TypeVar

from learch_torch.core.splits import SPLITS, check_split

R = TypeVar("R")


class GeneratedSplits:
    """Mixin of a generated-data dataclass with ``num_train``, ``num_val`` and ``num_test`` fields."""

    num_train: int
    num_val: int
    num_test: int

    def count(self, split: str) -> int:
        """How many records (worlds, objects, scenes, boards) ``split`` has."""
        return {"train": self.num_train, "val": self.num_val, "test": self.num_test}[split]


class CachedRecords(Generic[R]):
    """A task's records per split, read from ``root`` when it is set, else generated; each split once.

    Subclasses set ``root`` (None: generate) and implement :meth:`generate_split`; :meth:`read_records` reads
    through the task's ``data_format`` unless overridden (to check what was read).
    """

    root: str | Path | None
    data_format: Any

    def records(self, split: str) -> list[R]:
        """Records of a split, read from ``data.root`` or generated (cached)."""
        check_split(split)
        cache: dict[str, list[R]] = self.__dict__.setdefault("_records", {})
        if split not in cache:
            cache[split] = self.read_records(split) if self.root else self.generate_split(split)
        return cache[split]

    def read_records(self, split: str) -> list[R]:
        """The records of ``split`` under ``root`` (one-line errors naming the file)."""
        return list(self.data_format.read_split(self.root, split))

    def generate_split(self, split: str) -> list[R]:
        """The generated records of ``split`` (deterministic in the generator's seed and the split)."""
        raise NotImplementedError


__all__ = ["SPLITS", "CachedRecords", "GeneratedSplits"]
