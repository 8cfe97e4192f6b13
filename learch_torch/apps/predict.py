"""``learch-predict``: plan on new images from a checkpoint alone."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
from omegaconf import DictConfig, OmegaConf

from learch_torch.apps.common import load_trained
from learch_torch.io.navigation_folder import read_image
from learch_torch.tasks.navigation.render import costmap_image, overlay


def _cell(value: Any, name: str) -> tuple[int, int]:
    if value is None:
        raise ValueError(f"{name} is required: give {name}=[row,col]")
    v = OmegaConf.to_container(value) if not isinstance(value, (list, tuple)) else value
    if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(isinstance(x, int) for x in v):
        raise ValueError(f"{name} must be [row,col] with two integers, got {v!r}")
    return int(v[0]), int(v[1])


def _write_pictures(out: Path, suffix: str, image, result) -> None:
    cv2.imwrite(
        str(out / f"costmap{suffix}.png"), cv2.cvtColor(costmap_image(result["costs"]), cv2.COLOR_RGB2BGR)
    )
    over = overlay(image, result["costs"], plan=result["path"])
    cv2.imwrite(str(out / f"overlay{suffix}.png"), cv2.cvtColor(over, cv2.COLOR_RGB2BGR))


def predict(cfg: DictConfig) -> Path:
    """Answer one query (``image``, ``start``, ``goal``) or a ``queries`` JSON file; returns the JSON written."""
    trained = load_trained(cfg.checkpoint, cfg.device)
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.queries is not None:
        qpath = Path(cfg.queries)
        if not qpath.is_file():
            raise FileNotFoundError(f"queries file {qpath} does not exist")
        try:
            queries = json.loads(qpath.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{qpath}: invalid JSON ({exc})") from None
        if not isinstance(queries, list) or not all(isinstance(q, dict) for q in queries):
            raise ValueError(f'{qpath}: expected a list of {{"image": ..., "start": [r, c], "goal": [r, c]}}')
        answers = []
        for i, q in enumerate(queries):
            missing = {"image", "start", "goal"} - set(q)
            if missing:
                raise ValueError(f"{qpath}: query {i} lacks {sorted(missing)}")
            img_path = Path(q["image"]) if Path(q["image"]).is_absolute() else qpath.parent / q["image"]
            image = read_image(img_path if img_path.exists() else Path(q["image"]))
            res = trained.task.predict(
                trained.model,
                image,
                _cell(q["start"], f"query {i} start"),
                _cell(q["goal"], f"query {i} goal"),
            )
            _write_pictures(out, f"_{i}", image, res)
            answers.append({"image": str(q["image"]), "path": res["path"].tolist(), "cost": res["cost"]})
        target = out / "predictions.json"
        target.write_text(json.dumps(answers))
        return target
    if cfg.image is None:
        raise ValueError("give image=IMG.png start=[r,c] goal=[r,c], or queries=Q.json")
    image = read_image(cfg.image)
    res = trained.task.predict(trained.model, image, _cell(cfg.start, "start"), _cell(cfg.goal, "goal"))
    _write_pictures(out, "", image, res)
    target = out / "prediction.json"
    target.write_text(json.dumps({"path": res["path"].tolist(), "cost": res["cost"]}))
    return target
