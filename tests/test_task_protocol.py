"""The Task protocol: a task of a few lines (tests/argmin_task.py, with tests/conf/task/argmin.yaml) trains,
checkpoints, resumes, evaluates, predicts and distils through the four command-line tools with no change to
``apps/``, ``cli.py`` or core; a class that is not a task gets a one-line error."""

import json
import os

import numpy as np
import pytest
from helpers import ROOT, run_script

from learch_torch.core.task import Task, check_task
from learch_torch.io.checkpoint import load_checkpoint

TESTS = ROOT / "tests"
SEARCH = f"hydra.searchpath=[file://{TESTS / 'conf'}]"
# this checkout's package, not an installed one
ENV = {"PYTHONPATH": os.pathsep.join([str(TESTS), str(ROOT)])}


def run(script, *args, check=True):
    return run_script(script, *args, check=check, threads=1, env=ENV)


def test_the_argmin_task_implements_the_protocol():
    from argmin_task import ArgminTask

    task = ArgminTask()
    assert isinstance(task, Task) and check_task(task) is task
    ex = task.examples("train")
    assert len(ex.blocks) == 1 and ex.blocks[0].shape == (40 * 12, 4)  # every decision in one block


def test_a_class_that_is_not_a_task_is_refused():
    class NotATask:
        name = "x"

        def examples(self, split):
            return []

    with pytest.raises(TypeError, match=r"does not implement the Task protocol.*'predict'"):
        check_task(NotATask())


@pytest.mark.slow
def test_a_new_task_works_through_the_four_command_line_tools(tmp_path):
    run_dir = tmp_path / "run"
    common = [SEARCH, "task=argmin", "regressor.members=2", "regressor.steps=40", f"hydra.run.dir={run_dir}"]
    run("train.py", *common, "trainer.iterations=4", "logger.images_every=2")
    ck = run_dir / "checkpoints" / "last.pt"
    assert load_checkpoint(ck)["iteration"] == 4
    assert list((run_dir / "tb").glob("events.out.tfevents.*"))
    run("train.py", *common, "trainer.iterations=6", "trainer.resume=true")
    assert load_checkpoint(ck)["iteration"] == 6

    proc = run("evaluate.py", f"checkpoint={ck}", "split=test")
    metrics = json.loads(proc.stdout.strip().splitlines()[-1])
    assert metrics["examples"] == 10 and {"objective", "accuracy", "baseline_uniform"} <= set(metrics)
    # uniform costs pick candidate 0 (about 1 in 12 right); the learned costs must do far better
    assert metrics["accuracy"] >= 0.6 > metrics["baseline_uniform"]["accuracy"]

    rng = np.random.default_rng(3)
    queries = tmp_path / "q.json"
    queries.write_text(json.dumps([{"features": rng.normal(size=(12, 4)).tolist()} for _ in range(3)]))
    out = tmp_path / "pred"
    run("predict.py", f"checkpoint={ck}", f"queries={queries}", f"out_dir={out}")
    answers = json.loads((out / "predictions.json").read_text())
    assert len(answers) == 3 and all(0 <= a["choice"] < 12 for a in answers)
    bad = run("predict.py", f"checkpoint={ck}", f"out_dir={out}", check=False)
    assert bad.returncode == 2 and "queries=Q.json" in bad.stderr and "Traceback" not in bad.stderr
    # one query from its single-query keys (the task's query_keys; conf/predict.yaml names none of them)
    one = json.dumps(rng.normal(size=(12, 4)).round(4).tolist())
    run("predict.py", f"checkpoint={ck}", f"features={one}", f"out_dir={out}")
    assert 0 <= json.loads((out / "prediction.json").read_text())["choice"] < 12
    bad = run("predict.py", f"checkpoint={ck}", f"feature={one}", f"out_dir={out}", check=False)
    assert bad.returncode == 2
    assert bad.stderr.strip() == (
        "error: unknown query key 'feature' for task=argmin; did you mean features? its keys: features"
    )

    student = tmp_path / "student.pt"
    proc = run("distill.py", f"checkpoint={ck}", f"out={student}", "steps=100", "samples=400")
    assert json.loads(proc.stdout.strip().splitlines()[-1])["examples"] == 10
    run("evaluate.py", f"checkpoint={student}", "split=test")


@pytest.mark.slow
@pytest.mark.parametrize("regressor", ["mlp_ensemble", "tree", "linear"])
def test_every_regressor_survives_iterations_without_impulses(tmp_path, regressor):
    # One candidate per decision: every plan equals its demonstration, so no iteration has an impulse.
    run(
        "train.py",
        SEARCH,
        "task=argmin",
        "task.candidates=1",
        f"regressor={regressor}",
        "trainer.iterations=2",
        "logger=none",
        f"hydra.run.dir={tmp_path}",
    )
    model = load_checkpoint(tmp_path / "checkpoints" / "last.pt")["model"]
    assert len(model["terms"]) == 2 and all(t["alpha"] == 0.0 for t in model["terms"])


def test_what_a_task_fits_on_its_training_data_travels_in_the_checkpoint(tmp_path):
    from argmin_task import StatefulArgminTask

    from learch_torch.apps.common import load_trained
    from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, Trainer

    task = StatefulArgminTask()
    learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=2, hidden=3, steps=5), novelty=0.0)
    config = {"task": {"_target_": "argmin_task.StatefulArgminTask"}}
    Trainer(iterations=1, checkpoint_dir=str(tmp_path), progress=False).fit(
        learner, task.examples("train"), task.examples("val"), hooks=task, config=config
    )
    restored = load_trained(str(tmp_path / "last.pt")).task
    assert restored.fitted is not None and restored.fitted == task.fitted  # never rebuilt: it was restored
