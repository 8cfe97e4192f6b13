"""``learch-train``: train a cost function on a task's demonstrations."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf, open_dict

from learch_torch.apps.common import check_device, check_int, describe, resolve_data_root, say
from learch_torch.core.learners.base import state_of
from learch_torch.core.task import FitResume, FitRun, FittedModel, SelfFitting, Task, build_task, fits_itself
from learch_torch.io.checkpoint import load_checkpoint, save_checkpoint


def _checkpoint_dir(cfg: DictConfig, run_dir: Path) -> Path | None:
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
    ckdir = _checkpoint_dir(cfg, run_dir)
    resume = bool(cfg.trainer.get("resume", False))
    _check_run_dir(run_dir, ckdir, resume)
    resolved = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    task = build_task(cfg.task, f"task={cfg.task.get('name', '?')}")
    if fits_itself(task):  # the task's model is not a LEARCH cost function: the task fits it (SelfFitting)
        return _train_by_task(cast(SelfFitting, task), cfg, resolved, run_dir, ckdir, resume)
    # The regressor is injected; passing it through instantiate() would turn it into a config node.
    learner = instantiate(cfg.learner, _partial_=True)(regressor=instantiate(cfg.regressor))
    trainer = instantiate(cfg.trainer)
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
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(resolved)))
    logger = instantiate(cfg.logger)
    if hasattr(logger, "log_config"):
        logger.log_config(resolved, _hparams(resolved), metrics=[trainer.monitor, "train/objective"])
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


def _train_by_task(
    task: SelfFitting,
    cfg: DictConfig,
    resolved: dict[str, Any],
    run_dir: Path,
    ckdir: Path | None,
    resume: bool,
) -> dict[str, Any]:
    """Train a :class:`~learch_torch.core.task.SelfFitting` task's own model: the task optimises, this logs
    every reported iteration (TensorBoard scalars) and writes ``checkpoints/{last,best}.pt`` with the config and
    the fit's state; ``trainer.resume=true`` hands that state back (:class:`~learch_torch.core.task.FitResume`)
    so the fit continues after ``last.pt``'s iteration with its history and best iterate."""
    trainer = instantiate(cfg.trainer)
    what = f"task={getattr(task, 'name', '?')} with task.model={cfg.task.get('model', '?')}"
    if getattr(trainer, "backend", "local") != "local":
        raise ValueError(f"trainer.backend={trainer.backend}: {what} fits its own model, only locally")
    history: list[dict[str, float]] = []
    best: dict[str, float] = {}
    at: FitResume | None = None
    if resume and ckdir is not None and (ckdir / "last.pt").is_file():  # continue the task's own optimiser
        ck = load_checkpoint(ckdir / "last.pt")
        if ck.get("fitted_by") != "task" or "fit_state" not in ck:
            raise ValueError(
                f"trainer.resume=true: {ckdir / 'last.pt'} is not a checkpoint of {what} that can be continued; "
                "give a new hydra.run.dir=..."
            )
        diff = [k for k in ("task", "seed") if k in ck["config"] and ck["config"][k] != resolved.get(k)]
        if diff:
            raise ValueError(
                f"trainer.resume=true but the config differs from the checkpoint's in {diff}; resume with the "
                "same task and seed, or start a new run directory"
            )
        at = FitResume(int(ck["iteration"]), task.fitted_from_state(ck["model"]), dict(ck["fit_state"]))
        history, best = list(ck["history"]), dict(ck["best"])
        say(f"resuming {what} after iteration {at.iteration} of {int(trainer.iterations)}")
    if trainer.patience is not None:
        say(
            f"note: trainer.patience is ignored for {what}; best.pt is the iterate with the best {trainer.monitor}"
        )
    if callable(getattr(task, "describe", None)):
        for split in ("train", "val"):
            say(describe(cast(Task, task), split, None))
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(resolved)))
    logger = instantiate(cfg.logger)
    monitor = str(trainer.monitor)
    if hasattr(logger, "log_config"):
        logger.log_config(resolved, _hparams(resolved), metrics=[monitor, "train/objective"])
    task_state = state_of(task)

    def save(name: str, t: int, model: FittedModel, fit_state: dict[str, Any]) -> None:
        if ckdir is None:
            return
        save_checkpoint(
            ckdir / name,
            {
                "config": resolved,
                "fitted_by": "task",
                "model": model.state_dict(),
                "iteration": t,
                "history": history,
                "best": best,
                "fit_state": fit_state,
                **({"task_state": task_state} if task_state is not None else {}),
            },
        )

    every = int(trainer.save_every)
    # the latest report whose last.pt is not written yet (trainer.save_every > 1)
    unsaved: tuple[int, FittedModel, dict[str, Any]] | None = None

    def report(t: int, row: dict[str, float], model: FittedModel, fit_state: dict[str, Any]) -> None:
        nonlocal best, unsaved
        if t == 0 and monitor not in row:
            known = sorted(k for k in row if k.startswith("val/"))
            raise ValueError(
                f"trainer.monitor={monitor} is not a validation metric of {what}; known: {known}"
            )
        history.append({"iteration": t, **row})
        logger.scalars({k: v for k, v in row.items() if v is not None}, t)
        if monitor in row and (monitor not in best or row[monitor] < best[monitor]):
            best = {"iteration": t, **row}
            save("best.pt", t, model, fit_state)
        unsaved = None
        if t % every == 0 or t >= int(trainer.iterations):
            save("last.pt", t, model, fit_state)
        else:  # written at the next multiple of trainer.save_every, or when the fit ends first
            unsaved = (t, model, fit_state)

    try:
        task.fit(FitRun(int(trainer.iterations), int(trainer.seed), int(trainer.thread_budget), report, at))
        if unsaved is not None:
            save("last.pt", *unsaved)
    finally:
        logger.close()
    initial = history[0] if history and history[0]["iteration"] == 0 else {}
    return {
        "run_dir": str(run_dir),
        "iterations": int(history[-1]["iteration"]) if history else 0,
        "stopped_early": False,
        "final": history[-1] if history else {},
        "best": best,
        "initial": initial,
        "checkpoint_dir": None if ckdir is None else str(ckdir),
        "tensorboard": getattr(logger, "log_dir", None),
    }
