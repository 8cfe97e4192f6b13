"""``learch-evaluate``: a checkpoint's metrics on a data split, for any task."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from learch_torch.apps.common import (
    TaskFittedModel,
    check_int,
    data_mismatch,
    load_model,
    resolve_data_root,
    say,
)
from learch_torch.apps.pictures import pictures_dir, split_pictures
from learch_torch.core.evaluation import evaluate as evaluate_examples
from learch_torch.core.example import ExampleSet
from learch_torch.core.policy import path_policy
from learch_torch.core.task import HasBaselineMetrics, HasBaselines


def evaluate(
    cfg: DictConfig, tasks: Callable[[], Mapping[str, Mapping[str, Any]]] | None = None
) -> dict[str, Any]:
    """Metrics of the learned costs on ``cfg.split``, of uniform costs (the straight-line baseline) and of the
    task's own baselines (:class:`~learch_torch.core.task.HasBaselines`).

    Data the checkpoint's task cannot read is named as another task's where one of ``tasks()`` (name -> task
    config, ``conf/task/*.yaml``; loaded only then) reads it (:func:`~learch_torch.apps.common.data_mismatch`)."""
    if cfg.get("task") is not None:
        resolve_data_root(cfg.task)
    overrides = OmegaConf.to_container(cfg.task, resolve=True) if cfg.get("task") is not None else {}
    overrides = _drop_nulls(overrides)
    if cfg.threads is not None:
        check_int(cfg.threads, "threads", 1)
    trained = load_model(cfg.checkpoint, cfg.device, overrides)
    if isinstance(trained, TaskFittedModel):  # a model its task fitted itself: the task's own metrics
        if cfg.get("pictures"):
            say(
                "note: pictures=true: a model the task fits itself (task.model) draws no pictures; none written"
            )
        return {
            "split": cfg.split,
            "iteration": int(trained.checkpoint["iteration"]),
            **trained.task.evaluate_fitted(trained.model, cfg.split),
            **_baseline_metrics(trained.task, cfg.split),
        }
    try:
        examples = trained.task.examples(cfg.split)
    except (ValueError, FileNotFoundError) as exc:
        root = (overrides.get("data") or {}).get("root") or (trained.config["task"].get("data") or {}).get(
            "root"
        )
        raise data_mismatch(
            exc, cfg.checkpoint, trained.config["task"], root, cfg.split, tasks() if tasks else {}
        ) from None
    model = trained.model
    costs = examples.costs(lambda b, block: model.score(block, examples.shapes[b]), model.costs_from_score)
    metrics, _, plans = evaluate_examples(
        examples, costs, trained.objective, trained.task, cfg.threads, model=model
    )
    if cfg.get("pictures"):
        say(split_pictures(trained.task, examples, costs, plans, pictures_dir(cfg.checkpoint, cfg.split)))
    uniform = examples.costs(lambda _b, block: torch.zeros(block.shape[0], dtype=torch.float64), torch.exp)
    baseline, _, _ = evaluate_examples(examples, uniform, trained.objective, trained.task, cfg.threads)
    if path_policy(model) is not None:
        baseline.pop(
            "objective", None
        )  # a policy's objective is its moves' NLL: the MMP one is not comparable
    others = {}
    if isinstance(trained.task, HasBaselines):  # the rules the task's docs compare with, fitted on train
        try:
            train = (
                trained.task.examples("train")
                if getattr(trained.task, "baselines_fit_on_train", True)
                else ExampleSet.of([])
            )
        except (FileNotFoundError, ValueError) as exc:  # e.g. a data root holding only test/
            say(f"note: the task's baselines are fitted on the train split, which cannot be read: {exc}")
        else:
            for name, rule in trained.task.baselines(train, examples).items():
                m = evaluate_examples(examples, rule, trained.objective, trained.task, cfg.threads)[0]
                # a rule's costs only encode its answer (e.g. 1 on its path, 1e6 off it): their MMP objective
                # measures nothing, so only the task's metrics of the answer are reported
                others[f"baseline_{name}"] = {k: v for k, v in m.items() if k != "objective"}
    return {
        "split": cfg.split,
        "examples": len(examples),
        "iteration": int(trained.checkpoint["iteration"]),
        **metrics,
        "baseline_uniform": baseline,
        **others,
        **_baseline_metrics(trained.task, cfg.split),
    }


def _baseline_metrics(task: object, split: str) -> dict[str, Any]:
    """``baseline_NAME`` -> metrics of a task's policy baselines (:class:`~learch_torch.core.task.HasBaselineMetrics`)
    on ``split``; none (with a note) when the splits they are fitted on cannot be read."""
    if not isinstance(task, HasBaselineMetrics):
        return {}
    try:
        return {f"baseline_{name}": m for name, m in task.baseline_metrics(split).items()}
    except (FileNotFoundError, ValueError) as exc:
        say(f"note: the task's baselines are fitted on the train split, which cannot be read: {exc}")
        return {}


def _drop_nulls(d: Any) -> Any:
    """Nested dict without None values and without the dicts that become empty."""
    if not isinstance(d, dict):
        return d
    out = {}
    for k, v in d.items():
        v = _drop_nulls(v)
        if v is not None and v != {}:
            out[k] = v
    return out
