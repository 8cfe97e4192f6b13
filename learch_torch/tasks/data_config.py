"""The ``task.data`` config every task shares: ``root`` (a user folder, or null to generate) and ``generated``
(the fields of the task's generator dataclass), checked with one-line errors naming the unknown keys."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, TypeVar

T = TypeVar("T")


def parse_data_config(data: dict[str, Any] | None, generated: type[T]) -> tuple[Any, T]:
    """``(root, generated(**data["generated"]))`` from a task's ``data`` mapping.

    Raises:
        ValueError: ``task.data`` or ``task.data.generated`` has keys the task does not know.
    """
    data = dict(data or {})
    unknown = set(data) - {"root", "generated"}
    if unknown:
        raise ValueError(f"task.data has unknown keys {sorted(unknown)}; expected root and generated")
    gen = dict(data.get("generated") or {})
    known = {f.name for f in fields(generated)}  # type: ignore[arg-type]
    if set(gen) - known:
        raise ValueError(
            f"task.data.generated has unknown keys {sorted(set(gen) - known)}; known: {sorted(known)}"
        )
    return data.get("root"), generated(**gen)
