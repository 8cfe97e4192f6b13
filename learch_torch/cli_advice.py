"""The one-line advice of the command-line tools on a mistyped option, key, config group or value.

Each function returns the line to print (without ``error:``) or None when it has nothing to say: an unknown
``--flag`` (:func:`unknown_flag`), a value Hydra's grammar cannot read (:func:`grammar_advice`), a key or config
group option that does not exist (:func:`composition_advice`, "did you mean ...", from :mod:`difflib`) and a
``+key`` added to a class that takes no such argument (:func:`extra_key_advice`). ``+key`` is suggested only for
an argument the node's ``_target_`` class accepts.
"""

from __future__ import annotations

import difflib
import inspect
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

_SKIP = ("_target_", "_partial_", "_recursive_", "_convert_", "_args_")


def _closest(word: str, choices: Iterable[str]) -> list[str]:
    """The choices nearest ``word`` (difflib ratio at least 0.6): the best one and any about as near."""
    scored = sorted(
        ((difflib.SequenceMatcher(None, word, c).ratio(), c) for c in set(choices)),
        key=lambda t: (-t[0], t[1]),
    )
    if not scored or scored[0][0] < 0.6:
        return []
    return [c for r, c in scored[:3] if r >= max(0.6, scored[0][0] - 0.05)]


def _did_you_mean(word: str, choices: Iterable[str], spell: Callable[[str], str] = str) -> str:
    close = _closest(word, choices)
    return f"; did you mean {' or '.join(spell(c) for c in close)}?" if close else ""


def unknown_flag(argv: Sequence[str]) -> str | None:
    """``unknown option --hepl; did you mean --help?`` for a ``-flag`` Hydra does not take, else None."""
    from hydra._internal.utils import get_args_parser

    known = [o for action in get_args_parser()._actions for o in action.option_strings]
    for arg in argv:
        flag = arg.split("=", 1)[0]
        if arg.startswith("-") and flag not in known:
            close = _closest(flag, known)
            mean = f" (did you mean {' or '.join(close)}?)" if close else ""
            return f"unknown option {flag}{mean}; the tools take KEY=VALUE settings, and --help lists them"
    return None


def grammar_advice(argv: Sequence[str]) -> str | None:
    """The first ``KEY=VALUE`` whose value Hydra's override grammar cannot read, with the spelling that works."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parser = OverridesParser.create()
    for arg in argv:
        if arg.startswith("-"):
            continue
        try:
            parser.parse_override(arg)
        except HydraException:
            key, sep, value = arg.partition("=")
            if not sep:
                return f"{arg!r} is not a KEY=VALUE setting; write KEY=VALUE (e.g. trainer.iterations=5)"
            inner = value.strip()
            if inner[:1] == "(" and inner[-1:] == ")":
                fixed = f"{key}=[{inner[1:-1]}]"
                return f"{arg} is not a value Hydra reads; write {fixed} (a list in brackets; in zsh quote it: '{fixed}')"
            return (
                f"{arg} is not a value Hydra reads; quote a value with spaces or special characters: "
                f"{key}='{value}' (inside the shell's quotes: \"{key}='{value}'\")"
            )
    return None


def _keys(node: Any, prefix: str = "") -> list[str]:
    """Every dotted key of a config tree, inner nodes included."""
    out: list[str] = []
    if isinstance(node, dict):
        for k, v in node.items():
            if k in _SKIP:
                continue
            out.append(f"{prefix}{k}")
            out += _keys(v, f"{prefix}{k}.")
    return out


def _parameters(target: str) -> tuple[list[str], bool] | None:
    """The argument names of a ``_target_`` class or function, and whether it takes ``**kwargs``."""
    from hydra.utils import get_object

    try:
        sig = inspect.signature(get_object(target))
    except Exception:  # not importable or no signature: nothing to say
        return None
    names = [p.name for p in sig.parameters.values() if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    return names, any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values())


def _node(container: dict[str, Any], dotted: str) -> Any:
    node: Any = container
    for part in [p for p in dotted.split(".") if p]:
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _unknown_key(key: str, value: str, container: dict[str, Any], groups: Sequence[str]) -> str:
    """The advice for a key the composed config does not have."""
    parent, _, last = key.rpartition(".")
    node = _node(container, parent)
    target = node.get("_target_") if isinstance(node, dict) else None
    if isinstance(target, str):
        params = _parameters(target)
        if params is not None and last in params[0]:
            return (
                f"{key} is not in the config file, but {target.rsplit('.', 1)[-1]} takes {last}: add it with "
                f"+{key}={value}"
            )
    mean = _did_you_mean(key, [*_keys(container), *groups], lambda k: f"{k}={value}")
    takes = f" ({target.rsplit('.', 1)[-1]} takes no argument {last})" if isinstance(target, str) else ""
    return f"unknown key {key}{takes}{mean}"


def composition_advice(
    exc: BaseException, overrides: Sequence[str], compose: Callable[[list[str]], DictConfig], conf: Path
) -> str | None:
    """One line on why Hydra could not compose the config with ``overrides``, or None when not recognised.

    Args:
        exc: what composing raised.
        overrides: the command line's overrides.
        compose: composes the tool's config with a list of overrides.
        conf: the ``conf/`` folder (its sub-folders are the config groups).
    """
    from hydra.errors import MissingConfigException

    groups = sorted(p.name for p in conf.iterdir() if p.is_dir())
    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file and "/" in exc.missing_cfg_file:
        group, _, option = exc.missing_cfg_file.rpartition("/")
        options = list(exc.options or sorted(p.stem for p in (conf / group).glob("*.yaml")))
        mean = _did_you_mean(option, options, lambda o: f"{group}={o}")
        return f"{group}={option}: conf/{group}/ has no {option}.yaml{mean} (options: {', '.join(options)})"
    text = str(exc)
    m = re.match(r"Could not (override|append to config|delete from config)\.? .*?'([^']+)'", text)
    m = m or re.match(r"Could not (override) '([^']+)'", text)
    if m is None:
        return None
    key = m.group(2)
    given = [o for o in overrides if o.lstrip("+~").split("=", 1)[0] == key]
    value = given[-1].split("=", 1)[1] if given and "=" in given[-1] else "VALUE"
    if m.group(1) == "append to config":
        return f"{key} already exists: set it without '+' ({key}={value})"
    rest = [o for o in overrides if o not in given]
    try:
        cfg = compose(rest)
    except Exception:  # another override is bad too: the defaults' keys
        cfg = compose([])
    container = OmegaConf.to_container(cfg, resolve=False)
    assert isinstance(container, dict)
    container.pop("hydra", None)
    return _unknown_key(key, value, container, groups)


def extra_key_advice(cfg: DictConfig, overrides: Sequence[str]) -> str | None:
    """The first ``+key=VALUE`` added under a ``_target_`` class that takes no such argument (which Hydra
    accepts and the class then refuses), with the closest keys the node has."""
    container = OmegaConf.to_container(cfg, resolve=False)
    assert isinstance(container, dict)
    container.pop("hydra", None)
    for arg in overrides:
        if not arg.startswith("+") or "=" not in arg:
            continue
        key, value = arg.lstrip("+").split("=", 1)
        parent, _, last = key.rpartition(".")
        node = _node(container, parent)
        target = node.get("_target_") if isinstance(node, dict) else None
        params = _parameters(target) if isinstance(target, str) else None
        if params is None or params[1] or last in params[0]:
            continue
        mean = _did_you_mean(key, [f"{parent}.{p}" for p in params[0]], lambda k, v=value: f"{k}={v}")
        return f"{arg}: {target.rsplit('.', 1)[-1]} takes no argument {last}{mean}"
    return None
