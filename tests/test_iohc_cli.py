"""The linear Gibbs / IOHC models (task.model=gibbs|iohc, fitted by the task itself) through the real command
line for task=pedestrian and task=taxi: learch-train writes best/last checkpoints with the config and TensorBoard
scalars, learch-evaluate prints nll_per_step and next_step_accuracy, learch-predict answers a query;
trainer.resume=true continues the task's optimiser as an uninterrupted run; learch-distill (load_trained) says in
one line that it does not apply."""

import json

import pytest
import torch
from helpers import predict_pedestrian_query, run_script
from test_pedestrian import tiny_root

from learch_torch.io.checkpoint import CheckpointError

pytestmark = pytest.mark.slow

TAXI = [
    "task=taxi",
    "task.data.generated.rows=4",
    "task.data.generated.cols=4",
    "task.data.generated.num_train=10",
    "task.data.generated.num_val=5",
    "task.data.generated.num_test=5",
]


def _scalars(tb_dir, tag):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tb_dir))
    acc.Reload()
    return [(e.step, e.value) for e in acc.Scalars(tag)]


def _check_run(run_dir, iterations):
    ck = {n: torch.load(run_dir / "checkpoints" / f"{n}.pt", weights_only=True) for n in ("best", "last")}
    assert ck["last"]["iteration"] == iterations and ck["last"]["fitted_by"] == "task"
    hist = ck["last"]["history"]
    assert [h["iteration"] for h in hist] == list(range(iterations + 1))
    best = min(hist, key=lambda h: h["val/objective"])  # best.pt: the lowest validation NLL per step
    assert ck["best"]["iteration"] == best["iteration"]
    assert ck["best"]["config"]["task"]["model"] == ck["last"]["config"]["task"]["model"]
    tb = _scalars(run_dir / "tb", "val/nll_per_step")
    assert [s for s, _ in tb] == list(range(iterations + 1))
    assert [v for _, v in tb] == pytest.approx([h["val/nll_per_step"] for h in hist], rel=1e-6)
    return run_dir / "checkpoints" / "best.pt"


def test_pedestrian_gibbs_train_evaluate_predict(tmp_path):
    root = tiny_root(tmp_path / "data")
    run_dir = tmp_path / "run"
    args = ["task=pedestrian", "task.model=iohc", f"task.data.root={root}", "task.samples=10"]
    run_script("train.py", *args, "trainer.iterations=3", f"hydra.run.dir={run_dir}", threads=1)
    ck = _check_run(run_dir, 3)
    metrics = json.loads(run_script("evaluate.py", f"checkpoint={ck}", "split=test", threads=1).stdout)
    assert {"nll_per_step", "next_step_accuracy", "coverage", "baseline_initial"} <= set(metrics)
    assert metrics["nll_per_step"] > 0 and 0 <= metrics["next_step_accuracy"] <= 1
    out = tmp_path / "pred"
    answer = predict_pedestrian_query(ck, root, out)
    assert sum(s["probability"] for s in answer["next_step"]) == pytest.approx(1.0)
    assert len(answer["futures"]) == 10 and (out / "occupancy.png").is_file()
    # resume: 3 more iterations continue the task's own optimiser as one run of 6 would (history, TensorBoard)
    run_script(
        "train.py",
        *args,
        "trainer.iterations=6",
        "trainer.resume=true",
        f"hydra.run.dir={run_dir}",
        threads=1,
    )
    _check_run(run_dir, 6)
    from learch_torch.core.task import FitRun
    from learch_torch.tasks.pedestrian import PedestrianTask

    task = PedestrianTask(model="iohc", data={"root": str(root)}, samples=10)
    rows = [r.row for r in task.fit_steps(FitRun(6, 0, 1))]
    hist = torch.load(run_dir / "checkpoints" / "last.pt", weights_only=True)["history"]
    assert [h["val/objective"] for h in hist] == [r["val/objective"] for r in rows]
    other = run_script(
        "train.py",
        *args,
        "task.fit.step=1.0",
        "trainer.iterations=8",
        "trainer.resume=true",
        f"hydra.run.dir={run_dir}",
        check=False,
        threads=1,
    )
    assert other.returncode == 2
    assert (
        "error: trainer.resume: task.fit.step is 2.0 in the checkpoint, 1.0 on the command line"
        in other.stderr
    )
    from learch_torch.apps.common import load_trained  # what learch-distill loads

    with pytest.raises(CheckpointError, match="not a LEARCH cost function"):
        load_trained(str(ck))


def test_taxi_iohc_train_evaluate_predict(tmp_path):
    run_dir = tmp_path / "run"
    run_script(
        "train.py",
        *TAXI,
        "task.model=iohc",
        "trainer.iterations=3",
        "trainer.save_every=2",  # last.pt still holds the last iteration
        f"hydra.run.dir={run_dir}",
        threads=1,
    )
    ck = _check_run(run_dir, 3)
    metrics = json.loads(run_script("evaluate.py", f"checkpoint={ck}", "split=test", threads=1).stdout)
    assert {"nll_per_step", "next_step_accuracy", "turn_accuracy", "turn_log_prob"} <= set(metrics)
    assert metrics["nll_per_step"] == pytest.approx(-metrics["turn_log_prob"])
    assert metrics["nll_per_step"] < metrics["baseline_random"]["nll_per_step"]
    out = tmp_path / "pred"
    run_script("predict.py", f"checkpoint={ck}", "trip=[0,1]", "destination=15", f"out_dir={out}", threads=1)
    answer = json.loads((out / "prediction.json").read_text())
    assert answer["trip"] == [0, 1] and sum(t["probability"] for t in answer["next_turn"]) == pytest.approx(
        1.0
    )
    assert (out / "network.png").is_file()
