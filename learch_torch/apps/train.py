"""``learch-train``: train a cost function on a task's demonstrations."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf, open_dict

from learch_torch.apps.common import check_device, check_int, describe, resolve_data_root, say
from learch_torch.core.task import SelfFitting, Task, build_task, fits_itself
from learch_torch.core.trainer import Trainer, TrainResult
from learch_torch.io.checkpoint import load_checkpoint


def checkpoint_dir(cfg: DictConfig, run_dir: Path) -> Path | None:
    """Where the run's ``last.pt`` and ``best.pt`` go (``trainer.checkpoint_dir``; None: no checkpoints)."""
    ck = cfg.trainer.get("checkpoint_dir", "checkpoints") if cfg.get("trainer") is not None else None
    if ck is None or str(ck) == "":
        return None
    ck = Path(str(ck))
    return ck if ck.is_absolute() else Path.cwd() / ck


def _check_run_dir(run_dir: Path, ckdir: Path | None, resume: bool) -> None:
    """Refuse to overwrite an earlier run's checkpoints unless it is resumed; clear stale temporary files.

    A run directory is refused rather than versioned or silently resumed: the user named it (the default is a
    new time-stamped folder), so either they mean to continue it (``trainer.resume=true``) or they mistyped it.
    """
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"hydra.run.dir={run_dir} is an existing file; give a folder for the run")
    if ckdir is None:
        return
    if ckdir.exists() and not ckdir.is_dir():
        raise ValueError(f"trainer.checkpoint_dir={ckdir} is an existing file; give a folder")
    found = [n for n in ("last.pt", "best.pt") if (ckdir / n).is_file()]
    if found and not resume:
        raise ValueError(
            f"{ckdir} already holds {' and '.join(found)} of an earlier run; continue it with trainer.resume=true, "
            "or give a new hydra.run.dir=... (nothing was overwritten)"
        )
    if resume and not (ckdir / "last.pt").is_file():
        say(f"note: trainer.resume=true but {ckdir / 'last.pt'} does not exist: starting a new run")
    elif resume:
        say(f"resuming {ckdir / 'last.pt'} after iteration {load_checkpoint(ckdir / 'last.pt')['iteration']}")
    if ckdir.is_dir():
        for tmp in sorted(ckdir.glob(".*.pt.*.tmp")):
            tmp.unlink()
            say(f"note: removed {tmp}, a partial checkpoint left by an interrupted run")


def _hparams(resolved: dict[str, Any]) -> dict[str, Any]:
    """Flat ``group.key`` -> scalar hyperparameters of a run (lists and None as text) for TensorBoard."""
    out: dict[str, Any] = {}

    def walk(prefix: str, node: Any) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(node, (bool, int, float, str)):
            out[prefix] = node
        else:
            out[prefix] = str(node)

    for group in ("task", "learner", "regressor", "trainer"):
        if group in resolved:
            walk(group, resolved[group])
    for key in ("seed", "device"):
        if key in resolved:
            out[key] = resolved[key]
    return {k: v for k, v in out.items() if not k.endswith("_target_") and "checkpoint_dir" not in k}


def train(cfg: DictConfig, run_dir: str | Path = ".") -> dict[str, Any]:
    """Build task, learner, regressor, trainer and logger from ``cfg``, train, and return a summary.

    The run directory gets ``config.yaml`` (resolved), TensorBoard events and ``checkpoints/{last,best}.pt``.
    An existing run's checkpoints are never overwritten: without ``trainer.resume=true`` such a run directory
    is refused.
    """
    run_dir = Path(run_dir)
    if "seed" in cfg:
        check_int(cfg.seed, "seed")
    if "device" in cfg:
        check_device(cfg.device, "device")
    if cfg.get("task") is not None and "device" in cfg.task:
        check_device(cfg.task.device, "task.device")
    with open_dict(cfg):
        resolve_data_root(cfg.task)
    ckdir = checkpoint_dir(cfg, run_dir)
    _check_run_dir(run_dir, ckdir, bool(cfg.trainer.get("resume", False)))
    resolved = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    task = build_task(cfg.task, f"task={cfg.task.get('name', '?')}")
    trainer = instantiate(cfg.trainer)
    if fits_itself(task):  # the task's model is not a LEARCH cost function: the task fits it (SelfFitting)
        return _fit_task(cast(SelfFitting, task), trainer, cfg, resolved, run_dir, ckdir)
    # The regressor is injected; passing it through instantiate() would turn it into a config node.
    learner = instantiate(cfg.learner, _partial_=True)(regressor=instantiate(cfg.regressor))
    distributed = getattr(trainer, "backend", "local") == "ray"
    if distributed:  # the workers build their shards of the examples where they live (docs/scale.md)
        from learch_torch.distributed import check_ray_learner, require_ray

        try:
            require_ray()
        except ImportError as exc:  # one line, as every user error
            raise ValueError(str(exc)) from None
        check_ray_learner(learner)
    cache = str(trainer.feature_cache) if getattr(trainer, "feature_cache", None) else None
    where = None if cache is None else run_dir / "feature_cache" if cache == "auto" else Path(cache)
    if where is not None:
        say(f"feature cache: {where} (memory-mapped .npy files, docs/scale.md)")
    if not distributed:
        if where is not None:  # out of core: built shard by shard, memory-mapped
            from learch_torch.core.feature_cache import cached_examples

            train_examples, val_examples = (cached_examples(task, s, where / s) for s in ("train", "val"))
        else:
            train_examples, val_examples = task.examples("train"), task.examples("val")
        say(describe(task, "train", train_examples))
        if len(val_examples) or getattr(task, "root", None) is None:
            say(describe(task, "val", val_examples))
    logger = _start_run(cfg, resolved, run_dir, str(trainer.monitor))
    try:
        if distributed:
            from learch_torch.distributed import fit_ray

            ray_cfg = dict(getattr(trainer, "ray", None) or {})
            result = fit_ray(
                trainer,
                learner,
                resolved["task"],
                hooks=task,
                logger=logger,
                config=resolved,
                feature_cache=where,
                **ray_cfg,
            )
        else:
            result = trainer.fit(
                learner, train_examples, val_examples, hooks=task, logger=logger, config=resolved
            )
    finally:
        logger.close()
    return _summary(result, run_dir, ckdir, logger)


def _summary(result: TrainResult, run_dir: Path, ckdir: Path | None, logger: Any) -> dict[str, Any]:
    """What ``learch-train`` prints about a finished run."""
    initial = result.history[0] if result.history and result.history[0]["iteration"] == 0 else {}
    return {
        "run_dir": str(run_dir),
        "iterations": result.iterations,
        "stopped_early": result.stopped_early,
        "final": result.history[-1] if result.history else {},
        "best": result.best,
        "initial": initial,
        "checkpoint_dir": None if ckdir is None else str(ckdir),
        "tensorboard": getattr(logger, "log_dir", None),
    }


def _start_run(cfg: DictConfig, resolved: dict[str, Any], run_dir: Path, monitor: str) -> Any:
    """Write the run's ``config.yaml`` and start its logger (with the config and hparams)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(resolved)))
    logger = instantiate(cfg.logger)
    if hasattr(logger, "log_config"):
        logger.log_config(resolved, _hparams(resolved), metrics=[monitor, "train/objective"])
    return logger


def _fit_task(
    task: SelfFitting,
    trainer: Trainer,
    cfg: DictConfig,
    resolved: dict[str, Any],
    run_dir: Path,
    ckdir: Path | None,
) -> dict[str, Any]:
    """Fit a :class:`~learch_torch.core.task.SelfFitting` task's own model in the trainer's fit loop
    (:meth:`~learch_torch.core.trainer.Trainer.fit_task`): the same checkpoints, resume, selection, patience and
    TensorBoard scalars as a LEARCH run."""
    what = f"task={getattr(task, 'name', '?')} with task.model={cfg.task.get('model', '?')}"
    trainer.check_local_fit(what)  # refused before anything is written
    if callable(getattr(task, "describe", None)):
        for split in ("train", "val"):
            say(describe(cast(Task, task), split, None))
    logger = _start_run(cfg, resolved, run_dir, str(trainer.monitor))
    try:
        result = trainer.fit_task(task, logger=logger, config=resolved, what=what)
    finally:
        logger.close()
    return _summary(result, run_dir, ckdir, logger)
