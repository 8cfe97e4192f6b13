"""Pieces the applications share: building objects from configs and loading a trained model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hydra.utils import instantiate
from omegaconf import OmegaConf

from learch_torch.core.cost_function import CostFunction
from learch_torch.io.checkpoint import CheckpointError, load_checkpoint


@dataclass
class TrainedModel:
    """A checkpoint's cost function with the task it was trained for."""

    model: CostFunction
    task: Any
    config: dict[str, Any]
    checkpoint: dict[str, Any]


def load_trained(
    path: str, device: str = "cpu", task_overrides: dict[str, Any] | None = None
) -> TrainedModel:
    """Rebuild the task and the cost function from a checkpoint alone (no config file needed)."""
    ck = load_checkpoint(path)
    cfg = ck["config"]
    if "task" not in cfg:
        raise CheckpointError(f"checkpoint {path} has no task config; it was not written by learch-train")
    task_cfg = OmegaConf.create(cfg["task"])
    task_cfg.device = device
    if task_overrides:
        task_cfg = OmegaConf.merge(task_cfg, OmegaConf.create(task_overrides))
    try:
        model = CostFunction.from_state_dict(ck["model"], device)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(
            f"checkpoint {path} holds an incompatible model ({type(exc).__name__}: {exc})"
        ) from None
    return TrainedModel(model, instantiate(task_cfg, _convert_="all"), cfg, ck)
