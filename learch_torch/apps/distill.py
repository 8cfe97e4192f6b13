"""``scripts/distill.py``: compress a checkpoint's cost function into one network (thesis 11.2) and say what it
costs in accuracy."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from learch_torch.apps.common import check_device, check_int, check_out_file, load_trained
from learch_torch.core.cost_function import CostFunction
from learch_torch.core.distill import distill as distill_model
from learch_torch.core.evaluation import evaluate as evaluate_examples
from learch_torch.io.checkpoint import save_checkpoint


def _scorer(model: CostFunction) -> Callable[[int, torch.Tensor], torch.Tensor]:
    return lambda _b, block: model.score(block)


def _inference_seconds(model: Any, blocks: list[torch.Tensor]) -> float:
    t0 = time.perf_counter()
    for b in blocks:
        model.costs(b)
    return (time.perf_counter() - t0) / max(len(blocks), 1)


def distill(cfg: DictConfig) -> dict[str, Any]:
    """Fit the student on the checkpoint task's training split, compare on ``cfg.split``, write ``cfg.out``.

    The written checkpoint holds the source's config (plus a ``distilled_from`` note), the student model, the
    source's iteration and history, and the report; ``learch-predict`` and ``learch-evaluate`` accept it.
    """
    check_device(cfg.device)
    out = check_out_file(cfg.out, "out", bool(cfg.get("overwrite", False)))
    for key in ("hidden", "members", "steps", "samples"):
        check_int(cfg[key], key, 1)
    check_int(cfg.seed, "seed")
    if cfg.threads is not None:
        torch.set_num_threads(check_int(cfg.threads, "threads", 1))
    trained = load_trained(cfg.checkpoint, cfg.device)
    task, teacher = trained.task, trained.model
    train, held = task.examples("train"), task.examples(cfg.split)
    student, report = distill_model(
        teacher,
        train.blocks,
        held.blocks,
        hidden=int(cfg.hidden),
        members=int(cfg.members),
        activation=str(cfg.activation),
        steps=int(cfg.steps),
        lr=float(cfg.lr),
        samples=int(cfg.samples),
        generator=torch.Generator().manual_seed(int(cfg.seed)),
    )
    metrics = {}
    for name, model in (("teacher", teacher), ("student", student)):
        costs = held.costs(_scorer(model), model.costs_from_score)
        m, _, _ = evaluate_examples(held, costs, trained.objective, task)
        metrics[name] = {**m, "inference_seconds_per_map": _inference_seconds(model, held.blocks)}
    config = dict(trained.config)
    config["distilled_from"] = {
        "checkpoint": str(Path(cfg.checkpoint).resolve()),
        "settings": OmegaConf.to_container(cfg, resolve=True),
    }
    summary = {"split": cfg.split, "examples": len(held), **report.as_dict(), **metrics}
    save_checkpoint(
        out,
        {
            "config": config,
            "model": student.state_dict(),
            "objective": trained.objective.state_dict(),
            **(
                {"task_state": trained.checkpoint["task_state"]} if "task_state" in trained.checkpoint else {}
            ),
            "iteration": int(trained.checkpoint["iteration"]),
            "history": trained.checkpoint.get("history", []),
            "best": trained.checkpoint.get("best", {}),
            "distillation": summary,
        },
    )
    return {"out": str(cfg.out), **summary}
