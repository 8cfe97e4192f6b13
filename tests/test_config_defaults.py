"""One source of defaults: the Python signature (or dataclass field) of each config ``_target_`` holds the
default, and ``conf/`` must say the same. Every literal value of ``conf/{learner,regressor,trainer,task}/*.yaml``
equals the default of its target (nested ``_target_`` nodes such as ``step_size`` against their own class, a
task's ``data.generated`` against its ``Generated`` dataclass); ``${oc.select:KEY,FALLBACK}`` (a task's
specialisation) must fall back to that default. A yaml edited without the code, or the reverse, fails here; so
the Python API and ``learch-train`` build the same model from the same settings (the last test trains both)."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
import typing
from pathlib import Path
from typing import Any

import pytest
import yaml
from omegaconf import OmegaConf

CONF = Path(__file__).resolve().parents[1] / "conf"
SELECT = re.compile(r"^\$\{oc\.select:[^,]+,(.*)\}$")
# task arguments given as nested plain dicts whose defaults live in task-specific settings classes (their own
# tests cover them), and values that only exist at run time
NOT_PINNED = {
    "preshapes",
    "rays",
    "robot",
    "chomp",
    "expert_chomp",
    "grid",
    "fit",
    "expert",
    "learner_defaults",
}
NOT_PINNED |= {"trainer_defaults", "lags", "sigmas", "data"}  # data.generated: against the task's Generated


def target(path: str) -> Any:
    module, name = path.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)


def defaults(fn: Any) -> dict[str, Any]:
    """Keyword defaults of a class or factory; a factory taking ``**kwargs`` adds those of the dataclass it
    returns (its own keywords win)."""
    out: dict[str, Any] = {}
    cls = fn
    if not inspect.isclass(fn):
        params = inspect.signature(fn).parameters
        if any(p.kind is p.VAR_KEYWORD for p in params.values()):
            cls = typing.get_type_hints(fn)["return"]
    if dataclasses.is_dataclass(cls):
        for f in dataclasses.fields(cls):
            if f.default is not dataclasses.MISSING:
                out[f.name] = f.default
            elif f.default_factory is not dataclasses.MISSING:
                out[f.name] = f.default_factory()
    else:
        for name, p in inspect.signature(cls).parameters.items():
            if p.default is not inspect.Parameter.empty:
                out[name] = p.default
    if cls is not fn:
        for name, p in inspect.signature(fn).parameters.items():
            if p.default is not inspect.Parameter.empty:
                out[name] = p.default
    return out


def plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [plain(v) for v in value]
    return value


def literal(value: Any) -> tuple[bool, Any]:
    """(whether ``value`` is pinned, its value): an ``oc.select`` interpolation stands for its fallback; other
    interpolations (``${seed}``, ``${device}``, ``${hydra:...}``) are set at run time."""
    if isinstance(value, str) and "${" in value:
        m = SELECT.match(value)
        return (False, None) if m is None else (True, yaml.safe_load(m.group(1)))
    return True, value


def drift(node: dict[str, Any], where: str) -> list[str]:
    """Every key of ``node`` (a yaml mapping with ``_target_``) whose literal value differs from the default."""
    known = defaults(target(node["_target_"]))
    out = []
    for key, value in node.items():
        if key == "_target_" or key in NOT_PINNED:
            continue
        at = f"{where}.{key}"
        if key not in known:
            out.append(f"{at}: not a keyword of {node['_target_']}")
            continue
        if isinstance(value, dict) and "_target_" in value:  # a nested object: against the default object
            want = plain(known[key]) if known[key] is not None else {}
            for k, v in value.items():
                pinned, v = literal(v)
                if k != "_target_" and pinned and v != want.get(k):
                    out.append(f"{at}.{k}: yaml {v!r}, python {want.get(k)!r}")
            continue
        pinned, value = literal(value)
        if pinned and plain(known[key]) != value:
            out.append(f"{at}: yaml {value!r}, python {plain(known[key])!r}")
    return out


def yaml_files(group: str) -> list[Path]:
    return sorted((CONF / group).glob("*.yaml"))


@pytest.mark.parametrize(
    "path",
    [p for g in ("learner", "regressor", "trainer", "task") for p in yaml_files(g)],
    ids=lambda p: f"{p.parent.name}/{p.stem}",
)
def test_the_config_says_what_the_python_defaults_are(path):
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    assert isinstance(node, dict) and "_target_" in node
    problems = drift(node, path.parent.name)
    generated = (node.get("data") or {}).get("generated") if isinstance(node.get("data"), dict) else None
    cls = getattr(target(node["_target_"]), "Generated", None)
    if generated is not None and cls is not None:
        gen = defaults(cls)
        for key, value in generated.items():
            pinned, value = literal(value)
            if pinned and plain(gen.get(key)) != value:
                problems.append(f"task.data.generated.{key}: yaml {value!r}, python {plain(gen.get(key))!r}")
    assert not problems, f"{path.relative_to(CONF.parent)} and the code disagree: {problems}"


def test_the_check_catches_a_drifted_value():
    node = {"_target_": "learch_torch.core.learners.bundle.FunctionalBundle", "l2": 7.0, "prox": "auto"}
    assert drift(node, "learner") == ["learner.l2: yaml 7.0, python 0.5"]
    step = {"_target_": "learch_torch.core.step_sizes.StepSize", "schedule": "sqrt", "alpha0": 0.5}
    node = {"_target_": "learch_torch.core.learners.AdditiveLearch", "step_size": step}
    assert drift(node, "learner") == []
    node = {"_target_": "learch_torch.core.learners.ExponentiatedLearch", "novelty": "${oc.select:x.y,0.5}"}
    assert drift(node, "learner") == ["learner.novelty: yaml 0.5, python 1.0"]


def test_the_python_api_and_the_cli_build_the_same_model(tmp_path, one_torch_thread):
    """The same learner, regressor and task settings through hydra's composed config and through the classes'
    own defaults train to the same numbers (navigation example data, 2 iterations)."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from learch_torch.core import Trainer
    from learch_torch.core.learners import ExponentiatedLearch
    from learch_torch.core.regressors import MLPEnsembleRegressor
    from learch_torch.tasks.navigation import NavigationTask

    root = str(CONF.parent / "data" / "navigation_example")
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="train", overrides=[f"task.data.root={root}", "seed=0"])
    cli_task = instantiate(cfg.task, device="cpu")
    cli_learner = instantiate(cfg.learner, _partial_=True)(regressor=instantiate(cfg.regressor))
    api_task = NavigationTask(data={"root": root})
    api_learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor())
    assert repr(cli_learner) == repr(api_learner)

    def run(task, learner):
        trainer = Trainer(iterations=2, checkpoint_dir="", progress=False, torch_threads=1)
        return trainer.fit(learner, task.examples("train"), task.examples("val"), hooks=task).history

    cli, api = run(cli_task, cli_learner), run(api_task, api_learner)
    drop = ("time/",)
    assert [{k: v for k, v in r.items() if not k.startswith(drop)} for r in cli] == [
        {k: v for k, v in r.items() if not k.startswith(drop)} for r in api
    ]
