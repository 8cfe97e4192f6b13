"""Pieces the applications share: loading a trained model with its task and objective from a checkpoint, and
checking the keys every application has (device, seed, output paths) before any work starts."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import torch
from omegaconf import OmegaConf

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.objective import MMPObjective, objective_from_state
from learch_torch.core.task import FittedModel, SelfFitting, Task, build_task, fits_itself
from learch_torch.io.checkpoint import CheckpointError, load_checkpoint


@dataclass
class TrainedModel:
    """A checkpoint's cost function with the task it was trained for and the objective it descended."""

    model: CostFunction
    task: Task
    objective: MMPObjective
    config: dict[str, Any]
    checkpoint: dict[str, Any]


@dataclass
class TaskFittedModel:
    """A checkpoint of a model its task fitted itself (:class:`~learch_torch.core.task.SelfFitting`)."""

    model: FittedModel
    task: SelfFitting
    config: dict[str, Any]
    checkpoint: dict[str, Any]


def say(message: str) -> None:
    """An informational line for the person running the tool (stderr, so stdout stays machine-readable)."""
    print(message, file=sys.stderr, flush=True)


def check_device(device: object, key: str = "device") -> str:
    """``device`` as a torch device string that works here, or a ValueError saying why not and what to use."""
    name = str(device)
    try:
        dev = torch.device(name)
    except (RuntimeError, TypeError):
        raise ValueError(
            f"{key}={name} is not a device name; use {key}=cpu, {key}=cuda or {key}=cuda:N"
        ) from None
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            why = (
                "this torch is built without CUDA" if torch.version.cuda is None else "no CUDA GPU is visible"
            )
            raise ValueError(f"{key}={name}: CUDA is not available ({why}); use {key}=cpu")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise ValueError(
                f"{key}={name}: there are {torch.cuda.device_count()} CUDA devices (0-based); use {key}=cuda:0"
            )
    elif dev.type == "mps":
        if not torch.backends.mps.is_available():
            raise ValueError(f"{key}={name}: MPS is not available here; use {key}=cpu")
    elif dev.type != "cpu":
        raise ValueError(f"{key}={name}: only cpu, cuda and mps devices are supported; use {key}=cpu")
    return name


def check_int(value: object, key: str, minimum: int | None = None) -> int:
    """``value`` as an int (not a bool or a float), or a ValueError naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{key}={value} must be an integer")
    if minimum is not None and value < minimum:
        raise ValueError(f"{key}={value} must be at least {minimum}")
    return value


def check_out_file(path: object, key: str, overwrite: bool) -> Path:
    """An output file that may be written: not a folder, and not an existing file unless ``overwrite``."""
    p = Path(str(path))
    if p.is_dir():
        raise ValueError(f"{key}={p} is a folder; give a file name such as {p / 'out.pt'}")
    if p.exists() and not overwrite:
        raise ValueError(f"{key}={p} already exists; give another file name, or overwrite=true to replace it")
    return p


def resolve_data_root(task_cfg: Any) -> None:
    """Store ``task.data.root`` as an absolute path (in place), so a checkpoint finds its data from any working
    directory and a resumed run compares folders, not spellings."""
    data = task_cfg.get("data") if task_cfg is not None else None
    root = data.get("root") if data is not None and OmegaConf.is_dict(data) else None
    if data is not None and root is not None and str(root) != "":
        data.root = str(Path(str(root)).expanduser().resolve())


def load_trained(
    path: str, device: str = "cpu", task_overrides: dict[str, Any] | None = None
) -> TrainedModel:
    """Rebuild the task, the objective and the cost function from a checkpoint alone (no config file needed)."""
    loaded = load_model(path, device, task_overrides)
    if isinstance(loaded, TaskFittedModel):
        model = loaded.config.get("task", {}).get("model", "?")
        raise CheckpointError(
            f"checkpoint {path} holds a model its task fitted itself (task.model={model}), not a LEARCH cost "
            "function; use it with learch-evaluate or learch-predict"
        )
    return loaded


def load_model(
    path: str, device: str = "cpu", task_overrides: dict[str, Any] | None = None
) -> TrainedModel | TaskFittedModel:
    """A checkpoint's model with its task: a LEARCH cost function (:class:`TrainedModel`) or a model the task
    fitted itself (:class:`TaskFittedModel`)."""
    device = check_device(device)
    ck = load_checkpoint(path)
    cfg = ck["config"]
    if "task" not in cfg:
        raise CheckpointError(f"checkpoint {path} has no task config; it was not written by learch-train")
    by_task = ck.get("fitted_by") == "task"
    if "objective" not in ck and not by_task:
        raise CheckpointError(
            f"checkpoint {path} was written by an older learch-torch without its objective; retrain it"
        )
    task_cfg = OmegaConf.create(cfg["task"])
    saved_root = (task_cfg.get("data") or {}).get("root") if OmegaConf.is_dict(task_cfg.get("data")) else None
    override_root = ((task_overrides or {}).get("data") or {}).get("root")
    if (
        saved_root
        and override_root is None
        and not Path(saved_root).is_absolute()
        and not Path(saved_root).exists()
    ):
        raise ValueError(
            f"the checkpoint's task.data.root={saved_root} is a relative path (written by an older learch-torch) "
            f"and is not found from {Path.cwd()}; give task.data.root=DIR"
        )
    if "device" in task_cfg:
        task_cfg.device = device
    if task_overrides:
        task_cfg = OmegaConf.merge(task_cfg, OmegaConf.create(task_overrides))
    if by_task:
        task = build_task(task_cfg, f"the checkpoint's task ({path})")
        if not fits_itself(task):
            raise CheckpointError(
                f"checkpoint {path} holds a model fitted by its task, but the task config does not fit one "
                f"(task.model={task_cfg.get('model', '?')})"
            )
        if "task_state" in ck and hasattr(task, "load_state_dict"):
            task.load_state_dict(ck["task_state"])
        self_fitting = cast(SelfFitting, task)
        try:
            fitted = self_fitting.fitted_from_state(ck["model"])
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(
                f"checkpoint {path} holds an incompatible model ({type(exc).__name__}: {exc})"
            ) from None
        return TaskFittedModel(fitted, self_fitting, cfg, ck)
    try:
        model = CostFunction.from_state_dict(ck["model"], device)
        objective = objective_from_state(ck["objective"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(
            f"checkpoint {path} holds an incompatible model ({type(exc).__name__}: {exc})"
        ) from None
    task = build_task(task_cfg, f"the checkpoint's task ({path})")
    if "task_state" in ck and hasattr(task, "load_state_dict"):
        task.load_state_dict(ck["task_state"])  # what the task fitted on its training data (e.g. a PCA)
    return TrainedModel(model, task, objective, cfg, ck)


def describe(task: Task, split: str, examples: Any) -> str:
    """One line on what a split holds: the task's own description where it has one, else the example count."""
    fn = getattr(task, "describe", None)
    if callable(fn):
        return fn(split)
    return f"{split}: {len(examples)} examples"


def _data_format(task_cfg: Mapping[str, Any]) -> Any:
    """A task config's ``data_format``: its class's where it is a class attribute, else the built task's."""
    from hydra.utils import get_object

    target = task_cfg.get("_target_")
    fmt = getattr(get_object(str(target)), "data_format", None)
    if fmt is None or isinstance(fmt, property):
        cfg = OmegaConf.create(dict(task_cfg))
        if "device" in cfg:
            cfg.device = "cpu"
        fmt = getattr(build_task(cfg, f"the task {target}"), "data_format", None)
    return fmt


def _reads(task_cfg: Mapping[str, Any], root: Path, splits: list[str]) -> str | None:
    """``N records in SPLIT/`` when the task's data format reads a split of ``root``, else None."""
    try:
        fmt = _data_format(task_cfg)
        for split in splits:
            records = fmt.read_split(root, split)
            if len(records):
                return f"{len(records)} record{'' if len(records) == 1 else 's'} in {split}/"
    except Exception:  # not this task's data (or its extra is not installed)
        return None
    return None


TaskConfigs = Mapping[str, Mapping[str, Any]]
"""Task name -> task config (``conf/task/NAME.yaml``)."""


def data_mismatch(
    exc: Exception, path: str, task_cfg: Mapping[str, Any], root: object, split: str, tasks: TaskConfigs
) -> Exception:
    """What a checkpoint's task failing to read ``root`` means, as one line: the split is missing (and which
    exist), the data is another task's (``tasks``: name -> task config, e.g. ``conf/task/*.yaml``), or else the
    task's own error with the task the checkpoint was trained for.

    Args:
        exc: the task's error on reading the split.
        path: the checkpoint.
        task_cfg: the checkpoint's task config (``config["task"]``).
        root: the data root read (None: generated data, nothing to add).
        split: the split asked for.
        tasks: the task configs to try the data with.
    """
    if root is None or str(root) == "" or not Path(str(root)).is_dir():
        return exc
    root = Path(str(root))
    from learch_torch.core.splits import SPLITS

    splits = [s for s in SPLITS if (root / s).is_dir()]
    mine = next((n for n, c in tasks.items() if c.get("_target_") == task_cfg.get("_target_")), None)
    mine = mine or str(task_cfg.get("_target_", "?")).rsplit(".", 1)[-1]
    for name, cfg in tasks.items():
        if name == mine or cfg.get("_target_") == task_cfg.get("_target_"):
            continue
        found = _reads(cfg, root, splits or [split])
        if found:
            return ValueError(
                f"checkpoint {path} is a {mine} model; the data under {root} is {name} data ({found}): give "
                f"task.data.root a {mine} data folder, or a {name} checkpoint"
            )
    if split not in splits and splits:
        return ValueError(
            f"{root} has no {split}/ folder (split={split}); its splits: {', '.join(splits)}: give "
            f"split={splits[-1]}"
        )
    return ValueError(f"{exc} (checkpoint {path} was trained for task={mine}: is {root} {mine} data?)")
