"""Pieces the applications share: loading a trained model with its task and objective from a checkpoint."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hydra.utils import instantiate
from omegaconf import OmegaConf

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.objective import MMPObjective, objective_from_state
from learch_torch.core.task import Task, check_task
from learch_torch.io.checkpoint import CheckpointError, load_checkpoint


@dataclass
class TrainedModel:
    """A checkpoint's cost function with the task it was trained for and the objective it descended."""

    model: CostFunction
    task: Task
    objective: MMPObjective
    config: dict[str, Any]
    checkpoint: dict[str, Any]


def load_trained(
    path: str, device: str = "cpu", task_overrides: dict[str, Any] | None = None
) -> TrainedModel:
    """Rebuild the task, the objective and the cost function from a checkpoint alone (no config file needed)."""
    ck = load_checkpoint(path)
    cfg = ck["config"]
    if "task" not in cfg:
        raise CheckpointError(f"checkpoint {path} has no task config; it was not written by learch-train")
    if "objective" not in ck:
        raise CheckpointError(
            f"checkpoint {path} was written by an older learch-torch without its objective; retrain it"
        )
    task_cfg = OmegaConf.create(cfg["task"])
    if "device" in task_cfg:
        task_cfg.device = device
    if task_overrides:
        task_cfg = OmegaConf.merge(task_cfg, OmegaConf.create(task_overrides))
    try:
        model = CostFunction.from_state_dict(ck["model"], device)
        objective = objective_from_state(ck["objective"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(
            f"checkpoint {path} holds an incompatible model ({type(exc).__name__}: {exc})"
        ) from None
    task = check_task(instantiate(task_cfg, _convert_="all"), f"the checkpoint's task ({path})")
    return TrainedModel(model, task, objective, cfg, ck)
