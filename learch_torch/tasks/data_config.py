"""The ``task.data`` config every task shares: ``root`` (a user folder, or null to generate) and ``generated``
(the fields of the task's generator dataclass), checked with one-line errors naming the unknown keys; and the
small conversions and checks the tasks' configs and queries share."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import fields
from typing import Any, TypeVar

from learch_torch.engine.selection import check_mode

T = TypeVar("T")
# learner options a task may set when the command line does not (conf/learner/*.yaml read task.learner_defaults)
LEARNER_DEFAULT_KEYS = ("novelty", "alpha0")
TRAINER_DEFAULT_KEYS = ("monitor", "mode")


def parse_data_config(
    data: dict[str, Any] | None, generated: type[T], extra: tuple[str, ...] = ()
) -> tuple[Any, T]:
    """``(root, generated(**data["generated"]))`` from a task's ``data`` mapping.

    Args:
        data: ``task.data``.
        generated: the task's generator dataclass.
        extra: other keys ``task.data`` may have (the task reads them itself).

    Raises:
        ValueError: ``task.data`` or ``task.data.generated`` has keys the task does not know.
    """
    data = dict(data or {})
    keys = ("root", *extra, "generated")
    unknown = set(data) - set(keys)
    if unknown:
        expected = f"{', '.join(keys[:-1])} and {keys[-1]}"
        raise ValueError(f"task.data has unknown keys {sorted(unknown)}; expected {expected}")
    return data.get("root"), parse_fields(generated, data.get("generated"), "task.data.generated")


def check_keys(value: Mapping[str, Any] | None, known: Iterable[str], where: str) -> dict[str, Any]:
    """``value`` as a dict (null: empty), or a one-line ``ValueError`` naming its keys outside ``known``.

    Args:
        value: a config mapping (``task.fit``, ``task.robot``, ...).
        known: the keys it may have.
        where: its config path, in the message.
    """
    out = dict(value or {})
    known = set(known)
    if set(out) - known:
        raise ValueError(f"{where} has unknown keys {sorted(set(out) - known)}; known: {sorted(known)}")
    return out


def parse_fields(cls: type[T], value: Mapping[str, Any] | None, where: str) -> T:
    """The dataclass ``cls`` built from a config mapping (null: its defaults); unknown keys are a one-line
    ``ValueError`` naming them and ``where``."""
    return cls(**check_keys(value, (f.name for f in fields(cls)), where))  # type: ignore[arg-type]


def check_choice(value: Any, choices: Sequence[Any], key: str) -> Any:
    """``value`` if it is one of ``choices``, else a one-line ``ValueError`` naming ``key`` (``task.model``)."""
    if value not in choices:
        raise ValueError(f"{key} must be one of {tuple(choices)}, got {value!r}")
    return value


def finite_positive(value: Any, where: str, unit: str = "") -> float:
    """``value`` as a float if it is a finite number > 0 (a bool is not), else a one-line ``ValueError`` naming
    ``where`` (a config key, or ``FILE: field``) and the ``unit`` it is in.

    Args:
        value: the number read.
        where: what it is, in the message.
        unit: e.g. ``"metres"``, in the message.
    """
    ok = (
        isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    )
    if not ok:
        what = f"a finite number of {unit} > 0" if unit else "a finite number > 0"
        raise ValueError(f"{where} must be {what}, got {value!r}")
    return float(value)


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
