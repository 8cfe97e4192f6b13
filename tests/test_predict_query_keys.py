"""learch-predict takes a task's single-query keys from the checkpoint's task (its ``query_keys``), not from
``conf/predict.yaml``: a task defined outside the package (tests/argmin_task.py) predicts from ``features=...``
with no edit to the config, and an unknown key, or query keys without a checkpoint, get one line."""

import json
import sys

import numpy as np
import pytest
from argmin_task import ArgminTask
from helpers import ROOT
from omegaconf import OmegaConf

from learch_torch import cli
from learch_torch.apps.predict import APP_KEYS, checkpoint_query_keys, predict, query_overrides
from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, Trainer

FEATURES = np.random.default_rng(3).normal(size=(12, 4)).round(3).tolist()


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A one-iteration checkpoint of the argmin task, whose class lives outside the package."""
    out = tmp_path_factory.mktemp("argmin")
    task = ArgminTask()
    learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=2, hidden=3, steps=5), novelty=0.0)
    Trainer(iterations=1, checkpoint_dir=str(out), progress=False).fit(
        learner,
        task.examples("train"),
        task.examples("val"),
        hooks=task,
        config={"task": {"_target_": "argmin_task.ArgminTask"}},
    )
    return out / "last.pt"


def _cli(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["learch-predict", *args])
    code = 0
    try:
        cli.predict_main()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_predict_yaml_holds_only_the_app_keys():
    cfg = OmegaConf.load(ROOT / "conf" / "predict.yaml")
    assert set(cfg) - {"defaults", "hydra"} == set(APP_KEYS)


def test_the_checkpoint_names_its_tasks_keys(checkpoint):
    keys = checkpoint_query_keys(checkpoint)
    assert (keys.task, keys.keys) == ("argmin", ("features",))
    mapped = query_overrides([f"checkpoint={checkpoint}", "features=[[1,2]]", "out_dir=O", "hydra.run.dir=."])
    assert mapped == [f"checkpoint={checkpoint}", "++query.features=[[1,2]]", "out_dir=O", "hydra.run.dir=."]
    # a command line without query keys does not read the checkpoint (queries=Q.json, or its absence reported
    # by the application)
    assert query_overrides(["checkpoint=/does/not/exist.pt", "queries=Q.json"])[-1] == "queries=Q.json"


def test_a_task_outside_the_package_predicts_from_single_query_keys(
    checkpoint, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "pred"
    code, stdout, err = _cli(
        monkeypatch, capsys, f"checkpoint={checkpoint}", f"features={json.dumps(FEATURES)}", f"out_dir={out}"
    )
    assert code == 0, err
    assert "wrote" in stdout
    answer = json.loads((out / "prediction.json").read_text())
    assert 0 <= answer["choice"] < 12
    # the same query from a queries file, and from a config built in Python with the key given flat
    queries = tmp_path / "q.json"
    queries.write_text(json.dumps([{"features": FEATURES}]))
    code, _, err = _cli(
        monkeypatch, capsys, f"checkpoint={checkpoint}", f"queries={queries}", f"out_dir={out}"
    )
    assert code == 0, err
    assert json.loads((out / "predictions.json").read_text()) == [answer]
    flat = OmegaConf.create(
        {"checkpoint": str(checkpoint), "queries": None, "out_dir": str(tmp_path / "flat"), "device": "cpu"}
    )
    flat.features = FEATURES
    assert json.loads(predict(flat).read_text()) == answer


@pytest.mark.parametrize(
    "args, line",
    [
        (
            ["features=[[1,2]]"],
            "error: give checkpoint=CK: which single-query keys exist (here features=) "
            "depends on the checkpoint's task",
        ),
        (
            ["feature=[[1,2]]"],
            "error: unknown query key 'feature' for task=argmin; did you mean features? its keys: features",
        ),
        (["query.strat=1"], "error: unknown query key 'strat' for task=argmin; its keys: features"),
        (["image=x.png"], "error: unknown query key 'image' for task=argmin; its keys: features"),
    ],
)
def test_bad_query_keys_get_one_line(checkpoint, tmp_path, monkeypatch, capsys, args, line):
    ck = [f"checkpoint={checkpoint}"] if "checkpoint" not in line else []
    code, _, err = _cli(monkeypatch, capsys, *ck, *args, f"out_dir={tmp_path}")
    assert code == 2
    assert err.strip() == line
    assert not (tmp_path / "prediction.json").exists()


def test_an_unknown_key_in_a_python_config_is_refused_in_one_line(checkpoint, tmp_path):
    cfg = OmegaConf.create(
        {
            "checkpoint": str(checkpoint),
            "queries": None,
            "out_dir": str(tmp_path),
            "device": "cpu",
            "strat": 1,
        }
    )
    with pytest.raises(ValueError, match=r"^unknown query key 'strat' for task=argmin; its keys: features$"):
        predict(cfg)


def test_help_names_the_keys_of_the_checkpoints_task(checkpoint, monkeypatch, capsys):
    code, general, _ = _cli(monkeypatch, capsys, "--help")
    assert code == 0
    assert "they depend on the checkpoint's task" in general
    assert "task=navigation:" in general and "# [row, col] start cell" in general
    code, own, _ = _cli(monkeypatch, capsys, "--help", f"checkpoint={checkpoint}")
    assert code == 0
    assert "single-query keys of the checkpoint's task (task=argmin" in own and "  features: null" in own
    assert "task=navigation:" not in own
