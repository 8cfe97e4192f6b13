"""The ``task.data`` config every task shares: ``root`` (a user folder, or null to generate) and ``generated``
(the fields of the task's generator dataclass), checked with one-line errors naming the unknown keys; and the
small conversions and checks the tasks' configs and queries share."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import fields
from typing import Any, TypeVar

from learch_torch.engine.selection import check_mode

T = TypeVar("T")
# learner options a task may set when the command line does not (conf/learner/*.yaml read task.learner_defaults)
LEARNER_DEFAULT_KEYS = ("novelty", "alpha0")
TRAINER_DEFAULT_KEYS = ("monitor", "mode")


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


def check_counts(generated: object, names: Iterable[str]) -> None:
    """One-line ``ValueError`` unless each field ``names`` of a generator dataclass is a non-negative integer
    (a bool is not), named as ``task.data.generated.NAME``."""
    for name in names:
        v = getattr(generated, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"task.data.generated.{name} must be a non-negative integer, got {v!r}")


def _check_defaults(group: str, value: Any, keys: tuple[str, ...], check: Any) -> dict[str, Any]:
    """``task.GROUP`` as a dict whose keys are among ``keys``, each value passed through ``check(key, v)``."""
    out = dict(value or {})
    for key, v in out.items():
        if key not in keys:
            raise ValueError(f"task.{group} has unknown key {key!r}; known: {list(keys)}")
        check(key, v)
    return out


def check_learner_defaults(value: Any) -> dict[str, Any]:
    """A task's ``task.learner_defaults`` as a dict, each of :data:`LEARNER_DEFAULT_KEYS` a number >= 0.

    Raises:
        ValueError: one line naming an unknown key or a bad value.
    """

    def check(key: str, v: Any) -> None:
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and v >= 0):
            raise ValueError(f"task.learner_defaults.{key} must be a number >= 0, got {v!r}")

    return _check_defaults("learner_defaults", value, LEARNER_DEFAULT_KEYS, check)


def check_trainer_defaults(value: Any) -> dict[str, Any]:
    """A task's ``task.trainer_defaults`` as a dict: ``monitor`` a validation metric, ``mode`` min or max.

    Raises:
        ValueError: one line naming an unknown key or a bad value.
    """

    def check(key: str, v: Any) -> None:
        if key == "mode":
            check_mode(v, "task.trainer_defaults.mode")
        elif not (isinstance(v, str) and v.startswith("val/")):
            raise ValueError(f"task.trainer_defaults.{key} must be a validation metric val/..., got {v!r}")

    return _check_defaults("trainer_defaults", value, TRAINER_DEFAULT_KEYS, check)


def plain(value: Any) -> Any:
    """OmegaConf containers to plain lists and dicts (queries may come from Hydra overrides); anything else as is."""
    try:
        from omegaconf import OmegaConf

        if OmegaConf.is_config(value):
            return OmegaConf.to_container(value)
    except ImportError:  # pragma: no cover
        pass
    return value
