"""The golden cases: what each one runs, and how its result is written down and compared.

Every case is a function of a scratch folder that returns a JSON-able dict. The settings of every learner,
regressor, step size, task and trainer are written out in full (the Python defaults and the ``conf/`` defaults
disagree today and will be unified later: a golden must not depend on which default wins). Runs use one torch
thread and one planner thread, so the numbers are the same bits from run to run.

Families of cases:

- ``learner/*``: each learner variant, 3 iterations on ``data/navigation_example`` through the Python API
  (``Trainer.fit``): the history rows and a summary of the final model's costs on every validation example.
- ``task_fit/*``: the models the pedestrian and taxi tasks fit themselves (Gibbs, IOHC, three-step) and their
  MaxEnt models, 5 iterations through ``learch_torch.apps.train.train`` with a composed config.
- ``config/*``: the resolved ``train`` config of every task x learner (and the other regressors).
- ``evaluate/*``: ``learch_torch.apps.evaluate.evaluate`` of a tiny run of each family.
- ``checkpoint/*``: checkpoints stored next to the goldens (``data/checkpoint/*.pt``), loaded and evaluated.

Keys starting with ``time/`` are dropped everywhere, at any depth.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import learch_torch.core as core

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "conf"
DATA = Path(__file__).resolve().parent / "data"
NAVIGATION_DATA = ROOT / "data" / "navigation_example"
PEDESTRIAN_DATA = ROOT / "data" / "pedestrian_example"
CHECKPOINT_LIMIT = 200_000  # bytes: the stored checkpoints stay tiny


# ---------------------------------------------------------------------------------------------- JSON
def canonical(value: Any) -> Any:
    """``value`` as plain JSON types (numpy and torch scalars and arrays, tuples, paths), ``time/`` keys dropped.

    Args:
        value: a result, nested dicts and sequences of numbers and strings.

    Returns:
        The same data as dicts with string keys, lists, floats, ints, bools, strings and None.
    """
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items() if not str(k).startswith("time/")}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, torch.Tensor):
        return canonical(value.detach().cpu().tolist())
    if isinstance(value, np.ndarray):
        return canonical(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"no JSON form for {type(value).__name__}: {value!r}")


def dumps(value: Any) -> str:
    """The golden file's text: sorted keys, floats as ``repr`` (exact round trip), one trailing newline."""
    return json.dumps(canonical(value), indent=1, sort_keys=True, allow_nan=True) + "\n"


def mismatches(expected: Any, got: Any, path: str = "") -> Iterator[tuple[str, Any, Any]]:
    """Every place where ``got`` differs from ``expected``: ``==`` on numbers (NaN equals NaN), nothing looser.

    Args:
        expected: the stored golden (parsed JSON).
        got: the recomputed value, in the same canonical form.
        path: where in the result the two values are (for the messages).

    Yields:
        ``(key path, golden value, recomputed value)`` per difference.
    """
    if isinstance(expected, dict) and isinstance(got, dict):
        for k in sorted(set(expected) | set(got)):
            where = f"{path}[{k!r}]"
            if k not in got:
                yield where, expected[k], "<missing>"
            elif k not in expected:
                yield where, "<missing>", got[k]
            else:
                yield from mismatches(expected[k], got[k], where)
    elif isinstance(expected, list) and isinstance(got, list):
        if len(expected) != len(got):
            yield f"{path} (length)", len(expected), len(got)
        for i, (e, g) in enumerate(zip(expected, got, strict=False)):
            yield from mismatches(e, g, f"{path}[{i}]")
    elif isinstance(expected, float) and isinstance(got, float) and math.isnan(expected) and math.isnan(got):
        return
    elif type(expected) is bool or type(got) is bool:
        if type(expected) is not type(got) or expected != got:
            yield path, expected, got
    elif expected != got or isinstance(expected, (dict, list)) != isinstance(got, (dict, list)):
        yield path, expected, got


# ---------------------------------------------------------------------------------------------- helpers
def build(spec: Any) -> Any:
    """An object from a spec: a dict with ``class`` (a name in ``learch_torch.core``) and its keyword arguments.

    Args:
        spec: a dict with a ``class`` key (built, its arguments built first), or any other value (returned).

    Returns:
        The built object.
    """
    if isinstance(spec, dict) and "class" in spec:
        kwargs = {k: build(v) for k, v in spec.items() if k != "class"}
        return getattr(core, spec["class"])(**kwargs)
    return spec


@contextlib.contextmanager
def inside(folder: Path) -> Iterator[None]:
    """Run in ``folder`` (relative run folders, so that stored configs hold no scratch paths)."""
    folder.mkdir(parents=True, exist_ok=True)
    before = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def composed(config: str, overrides: list[str]) -> Any:
    """``conf/CONFIG.yaml`` composed with ``overrides``, as ``learch-train`` / ``learch-evaluate`` would."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config, overrides=overrides)


def as_overrides(settings: dict[str, Any]) -> list[str]:
    """``KEY=VALUE`` command-line overrides of ``settings`` (floats as ``repr``, None as null)."""

    def text(v: Any) -> str:
        if v is None:
            return "null"
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ",".join(text(x) for x in v) + "]"
        if isinstance(v, float):
            return repr(v)
        return str(v)

    return [f"{k}={text(v)}" for k, v in settings.items()]


def cost_summary(costs: np.ndarray) -> dict[str, Any]:
    """An exact summary of one example's (M,) costs: exactly rounded sum, min, max, and five fixed entries."""
    c = np.asarray(costs, dtype=np.float64).ravel()
    m = c.shape[0]
    at = sorted({0, m // 4, m // 2, (3 * m) // 4, m - 1})
    return {
        "n": m,
        "sum": math.fsum(c.tolist()),
        "min": float(c.min()),
        "max": float(c.max()),
        "at": {str(i): float(c[i]) for i in at},
    }


def model_costs(model: Any, examples: Any) -> list[dict[str, Any]]:
    """Per example the cost summary of ``model`` (a CostFunction, its prior included) on ``examples``."""
    costs = examples.costs(lambda _b, block: model.score(block), model.costs_from_score)
    return [{"name": ex.name, **cost_summary(c)} for ex, c in zip(examples, costs, strict=True)]


# ---------------------------------------------------------------------------------------------- settings
MLP = {
    "class": "MLPEnsembleRegressor",
    "members": 4,
    "hidden": 10,
    "activation": "sigmoid",
    "steps": 60,
    "lr": 0.03,
    "max_samples": 512,  # below the ~1000 impulses: the subsampling draws are pinned too
    "weight_decay": 0.0,
    "device": "cpu",
}
TREE = {"class": "TreeRegressor", "max_leaf_nodes": 10, "min_samples_leaf": 1, "max_samples": None}
LINEAR = {"class": "LinearRegressor", "ridge": 1e-6}
MMP = {"loss_floor": 0.05, "objective_kind": "mmp", "normalize": "path_length"}
NOVELTY_OFF = {
    "novelty": 0.0,
    "novelty_clusters": 32,
    "novelty_quantile": 0.9,
    "novelty_cap": 4.0,
    "novelty_in_training": False,
}
NOVELTY_ON = {**NOVELTY_OFF, "novelty": 1.0}


def _exp(regressor: dict, novelty: dict) -> dict:
    return {
        "class": "ExponentiatedLearch",
        "regressor": regressor,
        "step_size": {"class": "StepSize", "schedule": "sqrt", "alpha0": 1.0},
        **MMP,
        "l2": 0.0,
        "min_cost": 1e-3,
        **novelty,
    }


def _additive(regressor: dict) -> dict:
    return {
        "class": "AdditiveLearch",
        "regressor": regressor,
        "step_size": {"class": "StepSize", "schedule": "sqrt", "alpha0": 0.5},
        **MMP,
        "l2": 0.0,
        "min_cost": 0.01,
        **NOVELTY_OFF,
    }


def _linear_mmp(mode: str, average: bool) -> dict:
    return {
        "class": "LinearMMP",
        "step_size": {"class": "SubgradientStep", "schedule": "sqrt", "alpha0": 0.3},
        "l2": 0.001,
        "mode": mode,
        "average": average,
        "positivity": "augmented",
        **MMP,
        "min_cost": 0.001,
        "projection_steps": 10000,
        "regressor": None,
    }


def _mmpboost(regressor: dict) -> dict:
    return {
        "class": "MmpBoost",
        "regressor": regressor,
        "inner_iterations": 5,
        "step_size": {"class": "SubgradientStep", "schedule": "sqrt", "alpha0": 0.3},
        "l2": 0.001,
        "inner_average": True,
        "positivity": "augmented",
        **MMP,
        "min_cost": 0.001,
        "projection_steps": 10000,
    }


def _bundle(variant: str) -> dict:
    combination = variant == "combination"
    return {
        "class": "FunctionalBundle",
        "regressor": MLP,
        "l2": 0.5 if combination else 50.0,
        "variant": variant,
        "gap_tol": 1e-9,
        "max_qp_iterations": 20000,
        "ridge": 1e-10,
        **MMP,
        "min_cost": 0.01,
        "background": 1.0,
        "prox": 2.0 if combination else 0.0,
        "cuts": "local" if combination else "convex",
    }


LEARNERS: dict[str, dict] = {
    "exp_learch": _exp(MLP, NOVELTY_OFF),
    "exp_learch_novelty": _exp(MLP, NOVELTY_ON),
    "exp_learch_novelty_in_training": _exp(MLP, {**NOVELTY_ON, "novelty_in_training": True}),
    "additive": _additive(MLP),
    "additive_linear_regressor": _additive(LINEAR),
    "loglinear": {
        "class": "LogLinearLearch",
        "step_size": {"class": "StepSize", "schedule": "sqrt", "alpha0": 0.5},
        "ridge": 0.001,
        **MMP,
        "l2": 0.0,
        "regressor": None,
        **NOVELTY_OFF,
    },
    "linear_mmp_batch_averaged": _linear_mmp("batch", True),
    "linear_mmp_batch_last": _linear_mmp("batch", False),
    "linear_mmp_incremental_averaged": _linear_mmp("incremental", True),
    "linear_mmp_incremental_last": _linear_mmp("incremental", False),
    "mmpboost_tree": _mmpboost(TREE),
    "mmpboost_mlp": _mmpboost(MLP),
    "bundle_combination": _bundle("combination"),
    "bundle_values": _bundle("values"),
}

NAVIGATION_TASK = {
    "data": {"root": "data/navigation_example"},  # relative to the repository
    "sigmas": [1.0, 3.0, 5.0, 7.0, 9.0],
    "loss_radius": 3.0,
    "loss_scale": 0.1,
    "connectivity": 8,
    "match_radius": 3.0,
    "device": "cpu",
    "tile": 256,
}

TRAINER = {
    "iterations": 3,
    "patience": None,
    "monitor": "val/objective",
    "eval_every": 1,
    "threads": 1,
    "torch_threads": 1,
    "seed": 0,
    "resume": False,
    "checkpoint_dir": "",
    "save_every": 1,
    "train_metrics": True,
    "progress": False,
    "backend": "local",
    "ray": None,
    "feature_cache": None,
}


def learner_case(name: str) -> Callable[[Path], dict]:
    """A learner variant trained for 3 iterations on ``data/navigation_example`` through ``Trainer.fit``."""

    def run(workdir: Path) -> dict:
        del workdir  # nothing is written
        from learch_torch.tasks.navigation import NavigationTask

        spec = LEARNERS[name]
        task_args = {**NAVIGATION_TASK, "data": {"root": str(ROOT / NAVIGATION_TASK["data"]["root"])}}
        task = NavigationTask(**task_args)
        train, val = task.examples("train"), task.examples("val")
        result = core.Trainer(**TRAINER).fit(build(spec), train, val, hooks=task)
        return {
            "learner": spec,
            "task": NAVIGATION_TASK,
            "trainer": TRAINER,
            "history": result.history,
            "best": result.best,
            "iterations": result.iterations,
            "stopped_early": result.stopped_early,
            "val_costs": model_costs(result.model, val),
            "train_costs": model_costs(result.model, train),
        }

    return run


# ---------------------------------------------------------------------------------------------- learch-train runs
def trainer_overrides(iterations: int) -> dict[str, Any]:
    """Every ``trainer.*`` key of a golden ``learch-train`` run (checkpoints in ``run/``, relative)."""
    return {
        "seed": 0,
        "device": "cpu",
        "logger": "none",
        "trainer.iterations": iterations,
        "trainer.patience": None,
        "trainer.monitor": "val/objective",
        "trainer.eval_every": 1,
        "trainer.threads": 1,
        "trainer.torch_threads": 1,
        "trainer.resume": False,
        "trainer.checkpoint_dir": "run/checkpoints",
        "trainer.save_every": 1,
        "trainer.train_metrics": True,
        "trainer.progress": False,
        "trainer.backend": "local",
        "trainer.feature_cache": None,
    }


def _pedestrian(model: str, strategy: str = "joint") -> dict[str, Any]:
    return {
        "task": "pedestrian",
        "task.model": model,
        "task.data.root": str(PEDESTRIAN_DATA),
        "task.temperature": 2.0,
        "task.floor": 2.0,
        "task.sigmas": [1.0, 2.0, 4.0, 8.0],
        "task.lags": [1, 2, 4, 8],
        "task.horizon": 20,
        "task.cut_every": 10,
        "task.samples": 10,
        "task.coverage_mass": 0.9,
        "task.futures": 10,
        "task.fit.step": 2.0,
        "task.fit.schedule": "sqrt",
        "task.fit.objective": "nll",
        "task.fit.l2": 0.0,
        "task.fit.strategy": strategy,
        "task.fit.temperature": 1.0,
    }


def _taxi(model: str, features: str = "basic") -> dict[str, Any]:
    return {
        "task": "taxi",
        "task.model": model,
        "task.features": features,
        "task.data.root": None,
        "task.data.generated.seed": 0,
        "task.data.generated.rows": 4,
        "task.data.generated.cols": 4,
        "task.data.generated.num_train": 10,
        "task.data.generated.num_val": 5,
        "task.data.generated.num_test": 5,
        "task.temperature": 0.5,
        "task.fit.lr": 0.1,
        "task.fit.l2": 0.0,
        "task.fit.init_segment": 0.01,
    }


def _navigation() -> dict[str, Any]:
    return {
        "task": "navigation",
        "task.data.root": str(NAVIGATION_DATA),
        "task.sigmas": NAVIGATION_TASK["sigmas"],
        "task.loss_radius": 3.0,
        "task.loss_scale": 0.1,
        "task.connectivity": 8,
        "task.match_radius": 3.0,
    }


def _mlp_overrides(members: int = 2, hidden: int = 8, steps: int = 20) -> dict[str, Any]:
    return {
        "regressor": "mlp_ensemble",
        "regressor.members": members,
        "regressor.hidden": hidden,
        "regressor.activation": "sigmoid",
        "regressor.steps": steps,
        "regressor.lr": 0.03,
        "regressor.max_samples": 512,
        "regressor.weight_decay": 0.0,
    }


def _exp_overrides(objective_kind: str, novelty: float) -> dict[str, Any]:
    return {
        "learner": "exp_learch",
        "learner.step_size.schedule": "sqrt",
        "learner.step_size.alpha0": 1.0,
        "learner.loss_floor": 0.05,
        "learner.objective_kind": objective_kind,
        "learner.normalize": "path_length",
        "learner.l2": 0.0,
        "learner.novelty": novelty,
        "learner.novelty_clusters": 32,
        "learner.novelty_quantile": 0.9,
        "learner.novelty_cap": 4.0,
        "learner.novelty_in_training": False,
        **_mlp_overrides(),
    }


MMPBOOST_TREE_OVERRIDES = {
    "learner": "mmpboost",
    "learner.inner_iterations": 5,
    "learner.step_size.schedule": "sqrt",
    "learner.step_size.alpha0": 0.3,
    "learner.l2": 0.001,
    "learner.inner_average": True,
    "learner.positivity": "augmented",
    "learner.loss_floor": 0.05,
    "learner.objective_kind": "mmp",
    "learner.normalize": "path_length",
    "learner.min_cost": 0.001,
    "learner.projection_steps": 10000,
    "regressor": "tree",
    "regressor.max_leaf_nodes": 10,
    "regressor.min_samples_leaf": 1,
    "regressor.max_samples": None,
}

# name -> (task, learner and regressor settings, iterations) of the learch-train runs: the task_fit cases, then
# the runs behind the evaluate and checkpoint cases
RUNS: dict[str, tuple[dict[str, Any], int]] = {
    "pedestrian_gibbs": (_pedestrian("gibbs"), 5),
    "pedestrian_iohc": (_pedestrian("iohc"), 5),
    "pedestrian_iohc_three_step": (_pedestrian("iohc", "three_step"), 5),
    "pedestrian_maxent": ({**_pedestrian("maxent"), **_exp_overrides("nll", 0.0)}, 3),
    "taxi_gibbs": (_taxi("gibbs"), 5),
    "taxi_iohc": (_taxi("iohc"), 5),
    "taxi_iohc_full": (_taxi("iohc", "full"), 5),
    "taxi_maxent": ({**_taxi("maxent"), **_exp_overrides("nll", 0.0)}, 5),
    "navigation_exp_learch": ({**_navigation(), **_exp_overrides("mmp", 1.0)}, 2),
    "navigation_mmpboost": ({**_navigation(), **MMPBOOST_TREE_OVERRIDES}, 2),
    "pedestrian_iohc_short": (_pedestrian("iohc"), 2),
    "taxi_iohc_short": (_taxi("iohc"), 2),
}
TASK_FIT_RUNS = [n for n in RUNS if n.startswith(("pedestrian", "taxi")) and not n.endswith("_short")]


def run_overrides(name: str) -> list[str]:
    """The command-line overrides of run ``name``."""
    settings, iterations = RUNS[name]
    return as_overrides({**settings, **trainer_overrides(iterations)})


def train_run(name: str, workdir: Path) -> tuple[dict[str, Any], Path]:
    """``learch_torch.apps.train.train`` of run ``name`` in ``workdir/NAME``; its summary and checkpoint folder."""
    from learch_torch.apps.train import train

    folder = workdir / name
    with inside(folder):
        summary = train(composed("train", run_overrides(name)), "run")
    return summary, folder / "run" / "checkpoints"


def _portable(overrides: list[str]) -> list[str]:
    """The overrides as recorded: the repository's path written as ``<repo>``."""
    return [o.replace(str(ROOT), "<repo>") for o in overrides]


def task_fit_case(name: str) -> Callable[[Path], dict]:
    """A learch-train run of a pedestrian or taxi model: every history row (from ``last.pt``) and the summary."""

    def run(workdir: Path) -> dict:
        from learch_torch.io.checkpoint import load_checkpoint

        summary, ckdir = train_run(name, workdir)
        last = load_checkpoint(ckdir / "last.pt")
        return {
            "overrides": _portable(run_overrides(name)),
            "history": last["history"],
            "summary": {k: summary[k] for k in ("iterations", "stopped_early", "final", "best", "initial")},
        }

    return run


# ---------------------------------------------------------------------------------------------- configs
TASKS = sorted(p.stem for p in (CONF / "task").glob("*.yaml"))
CONF_LEARNERS = sorted(p.stem for p in (CONF / "learner").glob("*.yaml"))
CONF_REGRESSORS = sorted(p.stem for p in (CONF / "regressor").glob("*.yaml"))
# ${hydra:runtime.output_dir} only exists inside a Hydra run: the two keys that use it get fixed strings
FIXED_PATHS = ["trainer.checkpoint_dir=RUN_DIR/checkpoints", "logger.log_dir=RUN_DIR/tb"]


def _resolved(overrides: list[str]) -> dict[str, Any]:
    """The resolved ``train`` config with ``overrides``, or the error composing it (a fresh copy each call)."""
    return json.loads(_resolved_text(tuple(overrides)))


@functools.cache
def _resolved_text(overrides: tuple[str, ...]) -> str:
    try:
        cfg = composed("train", [*overrides, *FIXED_PATHS])
        out = {"overrides": list(overrides), "config": OmegaConf.to_container(cfg, resolve=True)}
    except Exception as exc:  # recorded: which combinations do not compose is a golden too
        out = {"overrides": list(overrides), "error": f"{type(exc).__name__}: {str(exc).splitlines()[0]}"}
    return dumps(out)


CONFIGS: dict[str, list[str]] = {
    **{f"{t}__{lr}": [f"task={t}", f"learner={lr}"] for t in TASKS for lr in CONF_LEARNERS},
    **{
        f"navigation__exp_learch__{r}": ["task=navigation", "learner=exp_learch", f"regressor={r}"]
        for r in CONF_REGRESSORS
    },
}


def config_case(name: str) -> Callable[[Path], dict]:
    """The resolved ``train`` config of ``CONFIGS[name]`` (task x learner, or a regressor)."""

    def run(workdir: Path) -> dict:
        del workdir
        return _resolved(CONFIGS[name])

    return run


def config_status(workdir: Path) -> dict:
    """Which of the ``CONFIGS`` compose and resolve today, the errors of the others, and the unresolved
    defaults of the keys the config goldens give fixed strings (``FIXED_PATHS``)."""
    del workdir
    out: dict[str, Any] = {"composes": [], "fails": {}}
    for name, overrides in CONFIGS.items():
        got = _resolved(overrides)
        if "error" in got:
            out["fails"][name] = got["error"]
        else:
            out["composes"].append(name)
    raw = OmegaConf.to_container(composed("train", []), resolve=False)
    assert isinstance(raw, dict)
    out["unresolved"] = {
        key: raw[key.split(".")[0]][key.split(".")[1]] for key in (f.split("=")[0] for f in FIXED_PATHS)
    }
    return out


# ---------------------------------------------------------------------------------------------- evaluate
def evaluate_checkpoint(path: Path, split: str, data_root: Path | None) -> dict[str, Any]:
    """``learch_torch.apps.evaluate.evaluate`` of a checkpoint, as ``learch-evaluate`` runs it."""
    from learch_torch.apps.evaluate import evaluate

    overrides = [f"checkpoint={path}", f"split={split}", "device=cpu", "threads=1"]
    if data_root is not None:
        overrides.append(f"task.data.root={data_root}")
    return evaluate(composed("evaluate", overrides))


# name -> (the run, its data folder for learch-evaluate)
EVALUATED: dict[str, tuple[str, Path | None]] = {
    "navigation_exp_learch": ("navigation_exp_learch", NAVIGATION_DATA),
    "navigation_mmpboost": ("navigation_mmpboost", NAVIGATION_DATA),
    "pedestrian_iohc": ("pedestrian_iohc_short", PEDESTRIAN_DATA),
    "taxi_iohc": ("taxi_iohc_short", None),
}


def evaluate_case(name: str) -> Callable[[Path], dict]:
    """A tiny learch-train run, then learch-evaluate of its ``last.pt`` on the test and validation splits."""

    def run(workdir: Path) -> dict:
        run_name, data_root = EVALUATED[name]
        _, ckdir = train_run(run_name, workdir)
        return {
            "overrides": _portable(run_overrides(run_name)),
            **{split: evaluate_checkpoint(ckdir / "last.pt", split, data_root) for split in ("test", "val")},
        }

    return run


def checkpoint_file(name: str) -> Path:
    """Where the stored checkpoint of case ``checkpoint/NAME`` lives."""
    return DATA / "checkpoint" / f"{name}.pt"


def make_checkpoint(name: str, workdir: Path) -> Path:
    """Train the run behind ``checkpoint/NAME`` and store its ``last.pt`` (regeneration only)."""
    import shutil

    run_name, _ = EVALUATED[name]
    _, ckdir = train_run(run_name, workdir)
    target = checkpoint_file(name)
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(ckdir / "last.pt", target)
    size = target.stat().st_size
    if size > CHECKPOINT_LIMIT:
        raise ValueError(f"{target} has {size} bytes, over the {CHECKPOINT_LIMIT} of a tiny checkpoint")
    return target


def checkpoint_case(name: str) -> Callable[[Path], dict]:
    """The stored checkpoint loads (``load_checkpoint``) and evaluates to the recorded numbers."""

    def run(workdir: Path) -> dict:
        del workdir
        from learch_torch.apps.common import load_model
        from learch_torch.io.checkpoint import load_checkpoint

        path = checkpoint_file(name)
        _, data_root = EVALUATED[name]
        ck = load_checkpoint(path)
        out: dict[str, Any] = {
            "keys": sorted(ck),
            "iteration": ck["iteration"],
            "fitted_by": ck.get("fitted_by"),
            "history": ck["history"],
            "best": ck["best"],
            **{split: evaluate_checkpoint(path, split, data_root) for split in ("test", "val")},
        }
        overrides = {} if data_root is None else {"data": {"root": str(data_root)}}
        loaded = load_model(str(path), "cpu", overrides)
        if ck.get("fitted_by") != "task":  # a LEARCH cost function: its costs on the validation maps
            out["val_costs"] = model_costs(loaded.model, loaded.task.examples("val"))
        return out

    return run


# ---------------------------------------------------------------------------------------------- the cases
@dataclass(frozen=True)
class Case:
    """One golden: ``compute(workdir)`` gives the result stored in ``data/NAME.json``.

    Attributes:
        name: ``family/name``; the golden file is ``data/NAME.json``.
        compute: the computation (given a scratch folder).
        checkpoint: for ``checkpoint/*`` cases, the stored checkpoint's name (written before ``compute``).
    """

    name: str
    compute: Callable[[Path], dict]
    checkpoint: str | None = None

    @property
    def path(self) -> Path:
        return DATA / f"{self.name}.json"


def all_cases() -> list[Case]:
    """Every golden case, in a fixed order."""
    cases = [Case(f"learner/{n}", learner_case(n)) for n in LEARNERS]
    cases += [Case(f"task_fit/{n}", task_fit_case(n)) for n in TASK_FIT_RUNS]
    cases += [Case(f"config/{n}", config_case(n)) for n in CONFIGS]
    cases.append(Case("config/compose_status", config_status))
    cases += [Case(f"evaluate/{n}", evaluate_case(n)) for n in EVALUATED]
    cases += [Case(f"checkpoint/{n}", checkpoint_case(n), checkpoint=n) for n in EVALUATED]
    return cases
