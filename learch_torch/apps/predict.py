"""``learch-predict``: answer a task's queries from a checkpoint alone, for any task.

A query file ``queries=Q.json`` holds a list of the task's query records; single-query overrides (navigation:
``image= start= goal=``) build one query from the command line. Answers go to ``prediction.json`` /
``predictions.json`` in ``out_dir``, the task's pictures beside them as PNG files. Earlier answers and pictures
in ``out_dir`` are not overwritten unless ``overwrite=true``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from omegaconf import DictConfig, OmegaConf

from learch_torch.apps.common import TaskFittedModel, TrainedModel, check_device, load_model
from learch_torch.core.task import Prediction

APP_KEYS = ("checkpoint", "queries", "out_dir", "device", "overwrite")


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


def predict(cfg: DictConfig) -> Path:
    """Answer one query (the task's single-query keys) or a ``queries`` JSON file; returns the JSON written."""
    check_device(cfg.device)
    out = Path(str(cfg.out_dir))
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir={out} is an existing file; give a folder")
    overwrite = bool(cfg.get("overwrite", False))
    if not isinstance(cfg.get("overwrite", False), bool):
        raise ValueError(f"overwrite={cfg.overwrite} must be true or false")
    single = {
        str(k): OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
        for k, v in cfg.items()
        if k not in APP_KEYS and v is not None
    }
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
            _write(out, f"_{i}", pred, overwrite)
            answers.append(pred.answer)
        target.write_text(json.dumps(answers))
        return target
    target = out / "prediction.json"
    trained = load_model(cfg.checkpoint, cfg.device)
    if not single:
        keys = " ".join(f"{k}=..." for k in getattr(trained.task, "query_keys", ()))
        raise ValueError(f"give the query as {keys}, or queries=Q.json" if keys else "give queries=Q.json")
    pred = _answer(trained, single, None)  # a bad query is reported first
    for path in (target, *(out / f"{name}.png" for name in pred.pictures)):
        _refuse_existing(path, overwrite)
    out.mkdir(parents=True, exist_ok=True)
    _write(out, "", pred, overwrite)
    target.write_text(json.dumps(pred.answer))
    return target
