"""What tasks share: generated-data split counts and seeds, a per-split record cache and query checks.

A task's generated data is a dataclass with ``num_train``, ``num_val``, ``num_test`` and ``seed`` among its
fields; :class:`GeneratedSplits` gives it ``count(split)``, ``rng(split, *salt)`` (the split's own random
stream) and ``in_order(items)`` (consecutive items per split, for data generated once for all splits). A task
that reads its records from ``data.root`` or generates them derives from :class:`CachedRecords` and writes only
how one split is generated (or all at once), and where it reads from when that is not ``root``. The query
helpers check a single query's keys and values with one-line errors: :func:`check_query` (required and unknown
keys, naming the missing ones and an example query), :func:`query_path` (a file beside the queries file),
:func:`query_int_pair` and :func:`query_int`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np

from learch_torch.core.splits import SPLITS, check_split

R = TypeVar("R")
T = TypeVar("T")


class GeneratedSplits:
    """Mixin of a generated-data dataclass with ``num_train``, ``num_val``, ``num_test`` and ``seed`` fields."""

    num_train: int
    num_val: int
    num_test: int
    seed: int

    def count(self, split: str) -> int:
        """How many records (worlds, objects, scenes, boards, tracks, trips) ``split`` has."""
        return {"train": self.num_train, "val": self.num_val, "test": self.num_test}[split]

    def rng(self, split: str, *salt: int) -> np.random.Generator:
        """The random stream of ``split``: ``default_rng([seed, SPLITS.index(split), *salt])``."""
        return np.random.default_rng([self.seed, SPLITS.index(split), *salt])

    def in_order(self, items: Sequence[T]) -> dict[str, list[T]]:
        """``items`` split in order: the first ``num_train`` to train, the next ``num_val`` to val, then test."""
        out, k = {}, 0
        for split in SPLITS:
            n = self.count(split)
            out[split] = list(items[k : k + n])
            k += n
        return out


class CachedRecords(Generic[R]):
    """A task's records per split, read when :meth:`record_root` is set, else generated; each split once.

    Subclasses set ``root`` (None: generate) and implement :meth:`generate_split` (one split) or
    :meth:`generate_all` (every split at once); :meth:`read_records` reads through the task's ``data_format``
    unless overridden (to check what was read).
    """

    root: str | Path | None
    data_format: Any

    def records(self, split: str) -> list[R]:
        """Records of a split, read from :meth:`record_root` or generated (cached)."""
        check_split(split)
        cache: dict[str, list[R]] = self.__dict__.setdefault("_records", {})
        if split not in cache:
            if self.record_root():
                cache[split] = self.read_records(split)
            else:
                every = self.generate_all()
                if every is None:
                    cache[split] = self.generate_split(split)
                else:
                    cache.update(every)
        return cache[split]

    def record_root(self) -> str | Path | None:
        """The folder the records are read from (default ``root``); None: they are generated."""
        return self.root

    def read_records(self, split: str) -> list[R]:
        """The records of ``split`` under :meth:`record_root` (one-line errors naming the file)."""
        root = self.record_root()
        assert root is not None
        return list(self.data_format.read_split(root, split))

    def generate_all(self) -> dict[str, list[R]] | None:
        """The generated records of every split at once, for data generated together; None (the default):
        each split is generated on its own by :meth:`generate_split`."""
        return None

    def generate_split(self, split: str) -> list[R]:
        """The generated records of ``split`` (deterministic in the generator's seed and the split)."""
        raise NotImplementedError


class SplitFolder(Generic[R]):
    """A task's ``data_format`` made of its folder module's ``read_split(root, split)`` and
    ``write_split(root, split, records)`` functions."""

    def __init__(
        self,
        read: Callable[[str | Path, str], list[R]],
        write: Callable[[str | Path, str, list[R]], Path],
    ) -> None:
        self._read, self._write = read, write

    def read_split(self, root: str | Path, split: str) -> list[R]:
        """The records of ``root/split``."""
        return self._read(root, split)

    def write_split(self, root: str | Path, split: str, records: Sequence[R]) -> Path:
        """Write ``records`` as ``root/split``; returns the folder."""
        return self._write(root, split, list(records))


def check_query(
    query: Mapping[str, Any],
    required: Iterable[str],
    example: str,
    known: Sequence[str] | None = None,
    task: str = "",
) -> None:
    """One-line ``ValueError`` unless every ``required`` key of a query is given (not null) and, with ``known``
    (the task's ``query_keys``), no other key is.

    Args:
        query: the query.
        required: keys that must be present and not null.
        example: a whole query as command-line keys (``image=IMG.png start=[r,c] goal=[r,c]``), shown after
            the missing keys.
        known: every key a query may have; None: extra keys are not checked.
        task: the task's name, in the unknown-key message.
    """
    missing = [k for k in required if query.get(k) is None]
    if missing:
        raise ValueError(f"the query lacks {missing}: give {example}, or queries=Q.json")
    if known is not None:
        unknown = sorted(set(query) - set(known))
        if unknown:
            raise ValueError(f"unknown query keys {unknown}; a {task} query has {list(known)}")


def query_path(value: str | Path, base_dir: str | Path | None) -> Path:
    """A query's file: a relative name is looked up beside ``base_dir`` (the queries file) first, then as given."""
    path = Path(value)
    if base_dir is not None and not path.is_absolute() and (Path(base_dir) / path).exists():
        return Path(base_dir) / path
    return path


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def query_int_pair(value: Any, name: str) -> tuple[int, int]:
    """A ``[row, col]`` pair of integers from a query value, or a one-line ``ValueError`` naming ``name``."""
    v = value.tolist() if isinstance(value, np.ndarray) else value
    if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(_is_int(x) for x in v):
        raise ValueError(f"{name} must be [row,col] with two integers, got {v!r}")
    return int(v[0]), int(v[1])


def query_int(value: Any, name: str, minimum: int, default: int) -> int:
    """An integer >= ``minimum`` (0 or 1) from a query value (null: ``default``), or a one-line ``ValueError``."""
    if value is None:
        return default
    if not _is_int(value) or value < minimum:
        kind = "a positive" if minimum >= 1 else "a non-negative"
        raise ValueError(f"{name} must be {kind} integer, got {value!r}")
    return int(value)


__all__ = [
    "SPLITS",
    "CachedRecords",
    "GeneratedSplits",
    "SplitFolder",
    "check_query",
    "query_int",
    "query_int_pair",
    "query_path",
]


class FitsOnlyItself:
    """The :class:`~learch_torch.core.task.Task` methods of a task whose model is never a LEARCH cost function
    (it fits its own: ``fits_itself`` is always true): each says so in one line. ``name`` is the task's name and
    ``own_model`` what it fits (``"its own chain model"``)."""

    name: str
    own_model: str

    def examples(self, split: str) -> Any:
        raise ValueError(
            f"task={self.name} fits {self.own_model} (learch-train runs it through the task's fit): it has no "
            "LEARCH examples"
        )

    def metrics(self, examples: Any, costs: Sequence[np.ndarray], plans: Sequence[Any]) -> dict[str, float]:
        raise ValueError(f"task={self.name} has no LEARCH examples; its metrics come from its own fit")

    def render(self, example: Any, costs: np.ndarray, aug_plan: Any, plan: Any) -> np.ndarray:
        raise NotImplementedError(f"task={self.name} has no LEARCH examples to draw")

    def predict(self, model: Any, query: Mapping[str, Any], base_dir: Path | None = None) -> Any:
        raise ValueError(
            f"task={self.name} predicts with {self.own_model} (a checkpoint of learch-train task={self.name})"
        )

    def fits_itself(self) -> bool:
        """Always: the task fits its model itself."""
        return True
