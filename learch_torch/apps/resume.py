"""``learch-train trainer.resume=true``: continue a run with the configuration its checkpoint holds.

A resumed run starts from ``last.pt``'s own (resolved) config; only what the command line changes is taken from
the freshly composed config: the keys it names (a group choice such as ``logger=none`` names the whole group,
unless it is the checkpoint's own choice again), and the keys whose composed value they change (``device=cuda`` changes ``task.device``). Keys that name the run's
folder (``${hydra:...}`` interpolations such as ``trainer.checkpoint_dir``) always come from this run. A change
under :data:`~learch_torch.engine.RESUME_MUST_MATCH` (task, learner, regressor, seed) is refused key by key with
both values; the rest (iterations, patience, logger, ...) may change.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from learch_torch.apps.common import resolve_data_root, say
from learch_torch.engine import RESUME_MUST_MATCH, resume_conflicts
from learch_torch.engine import config_leaves as _leaves
from learch_torch.io.checkpoint import load_checkpoint

_MISSING = object()


def _get(node: Any, key: str) -> Any:
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return _MISSING
        node = node[part]
    return node


def _set(node: dict[str, Any], key: str, value: Any) -> None:
    *parents, last = key.split(".")
    for part in parents:
        if not isinstance(node.get(part), dict):
            if value is _MISSING:  # nothing to remove
                return
            node[part] = {}
        node = node[part]
    if value is _MISSING:
        node.pop(last, None)
    else:
        node[last] = copy.deepcopy(value)


def _under(key: str, prefixes: Iterable[str]) -> bool:
    return any(key == p or key.startswith(p + ".") for p in prefixes)


def _target_of(node: Any, key: str) -> Any:
    """The ``_target_`` of the innermost node above ``key`` that has one (None: none has)."""
    parts = key.split(".")
    for n in range(len(parts) - 1, 0, -1):
        target = _get(node, ".".join(parts[:n]) + "._target_")
        if target is not _MISSING:
            return target
    return None


def given_keys(overrides: Sequence[str]) -> list[str]:
    """The config keys (or groups) a command line's overrides name, ``hydra.*`` left out."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    keys = [parser.parse_override(o).key_or_group for o in overrides]
    return [k for k in keys if k != "hydra" and not k.startswith("hydra.") and not k.startswith("hydra/")]


def _resolved(cfg: DictConfig) -> dict[str, Any]:
    out = copy.deepcopy(cfg)
    if out.get("task") is not None:
        resolve_data_root(out.task)
    return OmegaConf.to_container(out, resolve=True)  # type: ignore[return-value]


def conflicts(saved: Mapping[str, Any], config: Mapping[str, Any]) -> list[str]:
    """``KEY is A in the checkpoint, B on the command line`` for each differing leaf under
    :data:`~learch_torch.engine.RESUME_MUST_MATCH` (:func:`~learch_torch.engine.resume_conflicts`)."""
    return resume_conflicts(saved, config, "on the command line")


def resumed_config(
    saved: Mapping[str, Any], current: DictConfig, default: DictConfig, overrides: Sequence[str]
) -> tuple[DictConfig, list[str]]:
    """The config a resumed run continues with, and the keys the command line changed.

    Args:
        saved: the checkpoint's resolved config (``last.pt``'s ``config``).
        current: the config composed from the defaults and the command line.
        default: the config composed from the defaults alone (no override).
        overrides: the command line's overrides.

    Raises:
        ValueError: the command line changes a key the checkpoint must match; one line naming each key with the
            checkpoint's value and the command line's.
    """
    cur, base = _resolved(current), _resolved(default)
    named = given_keys(overrides)
    # a group chosen again as the checkpoint has it (task=footstep for a footstep run) keeps the checkpoint's
    # values: only its keys named on their own come from the command line
    again = {
        k
        for k in named
        if "." not in k
        and isinstance(_get(cur, k), Mapping)
        and _get(cur, f"{k}._target_") == _get(saved, f"{k}._target_") is not _MISSING
    }
    named = [k for k in named if k not in again]
    changed = {k for k, v in _leaves(cur).items() if _get(base, k) != v}
    changed |= {k for k in _leaves(base) if _get(cur, k) is _MISSING}
    changed = {k for k in changed if not _under(k, again) or _under(k, named)}
    run_keys = {
        k for k, v in _leaves(OmegaConf.to_container(current, resolve=False)).items() if "${hydra:" in str(v)
    }
    out = copy.deepcopy(dict(saved))
    for key in named:  # a named key or group: all of it from the command line
        _set(out, key, _get(cur, key))
    for key in sorted(changed | run_keys):  # what the named keys change, and this run's folders
        if _target_of(cur, key) == _target_of(out, key):
            _set(out, key, _get(cur, key))
    for key, value in _leaves(cur).items():  # keys a newer learch-torch added, where the class is the same
        if (
            _get(out, key) is _MISSING
            and not _under(key, RESUME_MUST_MATCH)
            and _target_of(cur, key) == _target_of(out, key)
        ):
            _set(out, key, value)
    bad = conflicts(saved, out)
    if bad:
        shown = bad if len(bad) <= 4 else [*bad[:4], f"and {len(bad) - 4} more"]
        these = "the override" if len(bad) == 1 else "these overrides"
        raise ValueError(f"trainer.resume: {'; '.join(shown)}; drop {these} or start a new run")
    return OmegaConf.create(out), [k for k in named if k != "trainer.resume"]


def resume_config(
    cfg: DictConfig, run_dir: str | Path, overrides: Sequence[str], default: Callable[[], DictConfig]
) -> DictConfig:
    """``cfg`` itself for a new run; for ``trainer.resume=true`` with a ``last.pt`` to continue, the
    checkpoint's config with the command line's changes (:func:`resumed_config`; ``default()`` composes the
    defaults alone)."""
    from learch_torch.apps.train import checkpoint_dir

    if cfg.get("trainer") is None or not bool(cfg.trainer.get("resume", False)):
        return cfg
    ckdir = checkpoint_dir(cfg, Path(run_dir))
    if ckdir is None or not (ckdir / "last.pt").is_file():
        return cfg
    saved = load_checkpoint(ckdir / "last.pt")["config"]
    out, named = resumed_config(saved, cfg, default(), overrides)
    given = f"; from the command line: {', '.join(named)}" if named else ""
    say(f"trainer.resume: the run goes on with the config {ckdir / 'last.pt'} holds{given}")
    return out
