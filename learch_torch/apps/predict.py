"""``learch-predict``: answer a task's queries from a checkpoint alone, for any task.

A query file ``queries=Q.json`` holds a list of the task's query records; single-query overrides (navigation:
``image= start= goal=``) build one query from the command line. Which single-query keys exist depends on the
checkpoint's task (its ``query_keys``), so ``conf/predict.yaml`` holds only the application's keys:
:func:`query_overrides` reads ``checkpoint=`` from the command line, looks up its task's keys and maps each flat
``KEY=VALUE`` onto the config node ``query`` (``++query.KEY=VALUE``) before Hydra composes the config; an
unknown key gets one line naming the task's keys. Answers go to ``prediction.json`` /
``predictions.json`` in ``out_dir``, the task's pictures beside them as PNG files. Earlier answers and pictures
in ``out_dir`` are not overwritten unless ``overwrite=true``.
"""

from __future__ import annotations

import difflib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from omegaconf import DictConfig, OmegaConf

from learch_torch.apps.common import TaskFittedModel, TrainedModel, check_device, load_model
from learch_torch.core.task import HasScaleNote, Prediction
from learch_torch.io.notes import note

APP_KEYS = ("checkpoint", "queries", "out_dir", "device", "overwrite")
QUERY = "query"  # the config node the command line's single-query keys are mapped onto
_FLAT = re.compile(r"^(?:query\.)?([A-Za-z_]\w*)$")


@dataclass(frozen=True)
class QueryKeys:
    """The single-query keys of one task, as ``learch-predict`` accepts them on the command line.

    Attributes:
        task: the task's name (``navigation``).
        keys: its ``query_keys``, in the task's order.
        help: key -> one-line meaning, from the task's optional ``query_help`` (for ``--help``).
    """

    task: str
    keys: tuple[str, ...]
    help: dict[str, str] = field(default_factory=dict)

    def unknown(self, key: str) -> str:
        """The one-line error for a key this task does not have."""
        its = (
            f"its keys: {', '.join(self.keys)}" if self.keys else "its queries come only from queries=Q.json"
        )
        close = difflib.get_close_matches(key, [*self.keys, *APP_KEYS], n=1, cutoff=0.6)
        mean = f"did you mean {close[0]}? " if close else ""
        return f"unknown query key {key!r} for task={self.task}; {mean}{its}"


def task_query_keys(task_cfg: Mapping[str, Any]) -> QueryKeys:
    """The single-query keys of a task config's class, read from the class (nothing is built or generated).

    Args:
        task_cfg: a task config with its ``_target_`` (a checkpoint's ``config["task"]``, ``conf/task/*.yaml``).

    Returns:
        The task's name, ``query_keys`` and ``query_help``; a task whose keys are not class attributes is built.

    Raises:
        ValueError: the config has no ``_target_`` or it cannot be imported.
    """
    from hydra.utils import get_object

    target = task_cfg.get("_target_")
    if not isinstance(target, str):
        raise ValueError("the task config has no _target_")
    try:
        cls = get_object(target)
    except Exception as exc:  # ImportError, AttributeError, Hydra's wrapper of both
        raise ValueError(f"the task class {target} cannot be imported ({exc})") from None
    name, keys, helps = (getattr(cls, a, None) for a in ("name", "query_keys", "query_help"))
    if not isinstance(name, str) or not isinstance(keys, (tuple, list)):
        from learch_torch.core.task import build_task

        task = build_task(OmegaConf.create(dict(task_cfg)), f"the task {target}")
        name, keys, helps = task.name, task.query_keys, getattr(task, "query_help", None)
    return QueryKeys(str(name), tuple(str(k) for k in keys), dict(helps or {}))


def checkpoint_query_keys(path: str | Path) -> QueryKeys:
    """The single-query keys of a checkpoint's task.

    Raises:
        CheckpointError: the checkpoint cannot be read or has no task config.
        ValueError: its task class cannot be imported.
    """
    from learch_torch.io.checkpoint import CheckpointError, load_checkpoint

    cfg = load_checkpoint(path)["config"]
    if not isinstance(cfg.get("task"), Mapping):
        raise CheckpointError(f"checkpoint {path} has no task config; it was not written by learch-train")
    try:
        return task_query_keys(cfg["task"])
    except ValueError as exc:
        raise ValueError(f"checkpoint {path}: {exc}") from None


def checkpoint_arg(overrides: Sequence[str]) -> str | None:
    """The value of the last ``checkpoint=`` override (Hydra's quoting undone), or None."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    found = [o for o in overrides if o.startswith("checkpoint=")]
    if not found:
        return None
    value = OverridesParser.create().parse_override(found[-1]).value()
    return None if value is None else str(value)


def query_overrides(overrides: Sequence[str], keys: QueryKeys | None = None) -> list[str]:
    """Map a command line's flat single-query overrides onto the config node ``query``.

    ``image=IMG.png`` becomes ``++query.image=IMG.png`` when ``image`` is one of the checkpoint's task's
    ``query_keys``; application keys, ``hydra.*``, dotted keys, ``+``/``~`` overrides and flags pass unchanged.
    The checkpoint is read only when the command line has a flat key that is not an application key.

    Args:
        overrides: the command line (``sys.argv[1:]``).
        keys: the task's keys when known; else read from the ``checkpoint=`` override's file.

    Returns:
        The command line Hydra composes ``conf/predict.yaml`` with.

    Raises:
        ValueError: a key the task does not have (one line naming its keys), or query keys without
            ``checkpoint=``.
        CheckpointError: the checkpoint cannot be read.
    """
    out: list[str] = []
    for arg in overrides:
        key, sep, value = arg.partition("=")
        m = _FLAT.match(key) if sep and not arg.startswith("-") else None
        if m is None or key in APP_KEYS:
            out.append(arg)
            continue
        if keys is None:
            ck = checkpoint_arg(overrides)
            if ck is None:
                close = difflib.get_close_matches(m.group(1), APP_KEYS, n=1, cutoff=0.6)
                if close:
                    raise ValueError(f"unknown key {m.group(1)}; did you mean {close[0]}={value}?")
                raise ValueError(
                    f"give checkpoint=CK: which single-query keys exist (here {m.group(1)}=) depends on the "
                    "checkpoint's task"
                )
            keys = checkpoint_query_keys(ck)
        if m.group(1) not in keys.keys:
            raise ValueError(keys.unknown(m.group(1)))
        out.append(f"++{QUERY}.{m.group(1)}={value}")
    return out


def _refuse_existing(path: Path, overwrite: bool) -> None:
    if path.exists() and not overwrite:
        raise ValueError(
            f"{path} already exists (an earlier prediction); give another out_dir=..., or overwrite=true to "
            "replace it"
        )


def _write(out: Path, suffix: str, prediction: Prediction, overwrite: bool) -> None:
    for name, picture in prediction.pictures.items():
        img = np.ascontiguousarray(picture)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise TypeError(
                f"the task's picture {name!r} must be (H, W, 3) uint8 RGB, got {img.dtype} {img.shape}"
            )
        target = out / f"{name}{suffix}.png"
        _refuse_existing(target, overwrite)
        if not cv2.imwrite(str(target), cv2.cvtColor(img, cv2.COLOR_RGB2BGR)):
            raise OSError(f"could not write {target}")


def _read_queries(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        raise FileNotFoundError(f"queries file {path} does not exist")
    try:
        queries = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: invalid JSON ({exc})") from None
    if not isinstance(queries, list) or not all(isinstance(q, dict) for q in queries):
        raise ValueError(f"{path}: expected a JSON list of query objects")
    if not queries:
        raise ValueError(f"{path}: the list of queries is empty")
    return queries


def _answer(
    trained: TrainedModel | TaskFittedModel, query: dict[str, Any], base_dir: Path | None
) -> Prediction:
    if isinstance(trained, TaskFittedModel):
        return trained.task.predict_fitted(trained.model, query, base_dir=base_dir)
    return trained.task.predict(trained.model, query, base_dir=base_dir)


def _single_query(cfg: DictConfig) -> dict[str, Any]:
    """The single query of a config: its ``query`` node and any other key that is not an application key (a
    config built in Python may give them flat), null keys left out."""
    flat = {k: v for k, v in cfg.items() if k not in (*APP_KEYS, QUERY)}
    node = cfg.get(QUERY)
    if node is not None and not OmegaConf.is_dict(node):
        raise ValueError(f"{QUERY} must be a mapping of the task's query keys, got {node!r}")
    items = [*(node.items() if node is not None else ()), *flat.items()]
    return {
        str(k): OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
        for k, v in items
        if v is not None
    }


def _note_scale(
    trained: TrainedModel | TaskFittedModel, query: Mapping[str, Any], base_dir: Path | None
) -> None:
    """The task's note when the query's scale differs from the training data's (:class:`HasScaleNote`)."""
    if isinstance(trained.task, HasScaleNote):
        text = trained.task.scale_note(query, base_dir)
        if text:
            note(text)


def predict(cfg: DictConfig) -> Path:
    """Answer one query (the task's single-query keys) or a ``queries`` JSON file; returns the JSON written."""
    check_device(cfg.device)
    out = Path(str(cfg.out_dir))
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir={out} is an existing file; give a folder")
    overwrite = bool(cfg.get("overwrite", False))
    if not isinstance(cfg.get("overwrite", False), bool):
        raise ValueError(f"overwrite={cfg.overwrite} must be true or false")
    single = _single_query(cfg)
    if cfg.queries is not None:
        if single:
            raise ValueError(f"give queries=Q.json or single-query keys, not both (got {sorted(single)})")
        qpath = Path(str(cfg.queries))
        queries = _read_queries(qpath)
        target = out / "predictions.json"
        _refuse_existing(target, overwrite)
        trained = load_model(cfg.checkpoint, cfg.device)
        out.mkdir(parents=True, exist_ok=True)
        answers = []
        for i, q in enumerate(queries):
            try:
                pred = _answer(trained, q, qpath.parent)
            except (ValueError, FileNotFoundError) as exc:
                raise type(exc)(f"{qpath}: query {i}: {exc}") from None
            _note_scale(trained, q, qpath.parent)
            _write(out, f"_{i}", pred, overwrite)
            answers.append(pred.answer)
        target.write_text(json.dumps(answers))
        return target
    target = out / "prediction.json"
    trained = load_model(cfg.checkpoint, cfg.device)
    task_keys = tuple(getattr(trained.task, "query_keys", ()))
    if not single:
        keys = " ".join(f"{k}=..." for k in task_keys)
        raise ValueError(f"give the query as {keys}, or queries=Q.json" if keys else "give queries=Q.json")
    for key in single:
        if key not in task_keys:
            raise ValueError(QueryKeys(str(getattr(trained.task, "name", "?")), task_keys).unknown(key))
    pred = _answer(trained, single, None)  # a bad query is reported first
    _note_scale(trained, single, None)
    for path in (target, *(out / f"{name}.png" for name in pred.pictures)):
        _refuse_existing(path, overwrite)
    out.mkdir(parents=True, exist_ok=True)
    _write(out, "", pred, overwrite)
    target.write_text(json.dumps(pred.answer))
    return target
