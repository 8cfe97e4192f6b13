"""``learch-train``: train a cost function on a task's demonstrations."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from learch_torch.core.task import check_task


def train(cfg: DictConfig, run_dir: str | Path = ".") -> dict[str, Any]:
    """Build task, learner, regressor, trainer and logger from ``cfg``, train, and return a summary.

    The run directory gets ``config.yaml`` (resolved), TensorBoard events and ``checkpoints/{last,best}.pt``.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(resolved)))
    task = check_task(instantiate(cfg.task, _convert_="all"), f"task={cfg.task.get('name', '?')}")
    # The regressor is injected; passing it through instantiate() would turn it into a config node.
    learner = instantiate(cfg.learner, _partial_=True)(regressor=instantiate(cfg.regressor))
    trainer = instantiate(cfg.trainer)
    logger = instantiate(cfg.logger)
    train_examples, val_examples = task.examples("train"), task.examples("val")
    try:
        result = trainer.fit(
            learner, train_examples, val_examples, hooks=task, logger=logger, config=resolved
        )
    finally:
        logger.close()
    initial = result.history[0] if result.history and result.history[0]["iteration"] == 0 else {}
    return {
        "run_dir": str(run_dir),
        "iterations": result.iterations,
        "stopped_early": result.stopped_early,
        "final": result.history[-1] if result.history else {},
        "best": result.best,
        "initial": initial,
    }
