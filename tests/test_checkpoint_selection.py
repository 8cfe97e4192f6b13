"""best.pt is a trained model, chosen by each task's headline metric or a fixed objective: per task, on its example
data (or its smallest generated set) with the default config, ``best.pt`` is better than iteration 0 in the
headline metric whenever training improves that metric, and predicting from it differs from the untrained model.

Each case trains through ``learch_torch.apps.train`` as ``learch-train`` does (in process, to keep the suite
short), once for the default run and once with ``trainer.iterations=0`` (the untrained model, saved by the same
code), then answers one query from both checkpoints as ``learch-predict`` does.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hydra import compose, initialize_config_dir

from learch_torch.apps.common import TaskFittedModel, load_model
from learch_torch.apps.train import train
from learch_torch.io.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"


def _navigation_query() -> dict[str, Any]:
    path = json.loads((DATA / "navigation_example/val/val_000.json").read_text())["paths"][0]
    return {"image": str(DATA / "navigation_example/val/val_000.png"), "start": path[0], "goal": path[-1]}


def _grasp_query() -> dict[str, Any]:
    grasp = json.loads((DATA / "grasp_example/test/test_000_sphere.json").read_text())["grasps"][0]
    return {"object": str(DATA / "grasp_example/test/test_000_sphere.obj"), "approach": grasp["approach"]}


def _footstep_query() -> dict[str, Any]:
    board = sorted((DATA / "footstep_example/val").glob("*.npy"))[0]
    step = json.loads(board.with_suffix(".json").read_text())["sequences"][0][0]
    return {"heights": str(board), "stance": step["stance"], "heading": step["heading"], "foot": step["foot"]}


def _pedestrian_query() -> dict[str, Any]:
    track = json.loads((DATA / "pedestrian_example/test/office_000.json").read_text())["tracks"][0]
    return {
        "map": str(DATA / "pedestrian_example/test/office_000.png"),
        "observed": track["cells"][:3],
        "goal": track["goal"],
        "horizon": 6,
    }


def _taxi_query() -> dict[str, Any]:
    return {"trip": [0, 1], "destination": 40}


# name -> (overrides, headline metric, "min" | "max" better, query)
CASES: dict[str, tuple[list[str], str, str, Callable[[], dict[str, Any]]]] = {
    "navigation": (
        ["task=navigation", f"task.data.root={DATA / 'navigation_example'}"],
        "cost_ratio",
        "min",
        _navigation_query,
    ),
    "footstep": (
        ["task=footstep", f"task.data.root={DATA / 'footstep_example'}"],
        "foothold_error_cm",
        "min",
        _footstep_query,
    ),
    # the documented command of docs/grasp.md
    "grasp": (
        [
            "task=grasp",
            f"task.data.root={DATA / 'grasp_example'}",
            "regressor.hidden=3",
            "learner.step_size.alpha0=0.3",
        ],
        "fingertip_loss_cm",
        "min",
        _grasp_query,
    ),
    # pedestrian MaxEnt takes 3 s an iteration: 5 of them (the headline improves from the first)
    "pedestrian_maxent": (
        ["task=pedestrian", f"task.data.root={DATA / 'pedestrian_example'}", "trainer.iterations=5"],
        "nll_per_step",
        "min",
        _pedestrian_query,
    ),
    "pedestrian_gibbs": (
        ["task=pedestrian", f"task.data.root={DATA / 'pedestrian_example'}", "task.model=gibbs"],
        "nll_per_step",
        "min",
        _pedestrian_query,
    ),
    "pedestrian_iohc": (
        ["task=pedestrian", f"task.data.root={DATA / 'pedestrian_example'}", "task.model=iohc"],
        "nll_per_step",
        "min",
        _pedestrian_query,
    ),
    "taxi_maxent": (["task=taxi", "learner.objective_kind=nll"], "turn_log_prob", "max", _taxi_query),
    "taxi_gibbs": (["task=taxi", "task.model=gibbs"], "turn_log_prob", "max", _taxi_query),
    "taxi_iohc": (["task=taxi", "task.model=iohc"], "turn_log_prob", "max", _taxi_query),
}


def _run(overrides: list[str], run_dir: Path) -> Path:
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            config_name="train",
            overrides=[
                *overrides,
                f"trainer.checkpoint_dir={run_dir / 'checkpoints'}",
                "logger=none",
                "trainer.progress=false",
                "trainer.torch_threads=1",
            ],
        )
    train(cfg, run_dir)
    return run_dir / "checkpoints"


def _answer(checkpoint: Path, query: dict[str, Any]) -> dict[str, Any]:
    trained = load_model(str(checkpoint))
    if isinstance(trained, TaskFittedModel):
        return trained.task.predict_fitted(trained.model, query).answer
    return trained.task.predict(trained.model, query).answer


@pytest.mark.parametrize("name", list(CASES))
def test_best_checkpoint_improves_the_headline_metric_and_changes_the_answer(name, tmp_path):
    overrides, headline, mode, query = CASES[name]
    ckdir = _run(overrides, tmp_path / "run")
    history = load_checkpoint(ckdir / "last.pt")["history"]
    best = load_checkpoint(ckdir / "best.pt")
    key = f"val/{headline}"
    sign = 1.0 if mode == "min" else -1.0
    first = sign * history[0][key]
    if any(sign * row[key] < first for row in history[1:] if key in row):  # training improved the headline
        assert best["iteration"] > 0, f"{name}: best.pt is the untrained model"
        assert sign * best["best"][key] < first, (
            f"{name}: best.pt (iteration {best['iteration']}) has {key}={best['best'][key]}, no better than the "
            f"untrained {history[0][key]}"
        )
    untrained = _run([*overrides, "trainer.iterations=0"], tmp_path / "untrained") / "best.pt"
    assert load_checkpoint(untrained)["iteration"] == 0
    assert _answer(ckdir / "best.pt", query()) != _answer(untrained, query()), (
        f"{name}: same answer as untrained"
    )
