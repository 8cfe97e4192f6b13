"""task=ladar through the applications: learch-train fits the AMN in the fit loop (best.pt by val/accuracy,
last.pt, TensorBoard curves), trainer.resume=true continues it as one uninterrupted fit, the checkpoint alone
evaluates the test scenes, and learch-predict (the real command line) labels a new point cloud with a picture."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from helpers import run_script, tensorboard_tags

pytest.importorskip("maxflow", reason="PyMaxflow (the ladar extra) is not installed")

from learch_torch.apps.common import load_model  # noqa: E402
from learch_torch.core.task import FitRun  # noqa: E402
from learch_torch.tasks.ladar import LadarTask  # noqa: E402
from learch_torch.tasks.ladar.scene import GeneratedScene, generate_scene  # noqa: E402

pytestmark = pytest.mark.slow
SMALL = [
    "task.data.generated.points=3000",
    "task.data.generated.poses=4",
    "task.train_scenes=1",
    "task.test_scenes=1",
]


def _train(run_dir, *overrides):
    base = ["task=ladar", *SMALL, f"hydra.run.dir={run_dir}", "logger=tensorboard", "trainer.progress=false"]
    run_script("train.py", *base, *overrides, threads=1)


def test_ladar_train_resume_evaluate_predict(tmp_path):
    run_dir = tmp_path / "run"
    _train(run_dir, "trainer.iterations=2", "task.fit.method=newton")
    _train(run_dir, "trainer.iterations=4", "task.fit.method=newton", "trainer.resume=true")
    ck = {n: torch.load(run_dir / "checkpoints" / f"{n}.pt", weights_only=True) for n in ("best", "last")}
    hist = ck["last"]["history"]
    assert ck["last"]["iteration"] == 4 and ck["last"]["fitted_by"] == "task"
    assert [h["iteration"] for h in hist] == [0, 1, 2, 3, 4]
    assert ck["best"]["iteration"] == max(hist, key=lambda h: h["val/accuracy"])["iteration"]
    scalars = tensorboard_tags(run_dir)["scalars"]
    assert {"train/objective", "train/accuracy", "val/accuracy", "val/amn_accuracy"} <= set(scalars)
    # the resumed run (Newton's H carried in last.pt) equals one uninterrupted fit of 4 iterations
    task = LadarTask(
        data={"generated": {"points": 3000, "poses": 4}},
        train_scenes=1,
        test_scenes=1,
        fit={"method": "newton"},
    )
    rows = [r.row for r in task.fit_steps(FitRun(4, 0, 1))]
    assert [h["train/objective"] for h in hist] == pytest.approx(
        [r["train/objective"] for r in rows], rel=1e-6
    )
    trained = load_model(str(run_dir / "checkpoints" / "last.pt"))
    metrics = trained.task.evaluate_fitted(trained.model, "test")
    assert metrics["scenes"] == 1 and 0.5 <= metrics["accuracy"] <= 1
    points, labels = generate_scene(GeneratedScene(points=3000, poses=4, seed=9), 0)
    cloud = tmp_path / "cloud.npy"
    np.save(cloud, points)
    out = tmp_path / "pred"
    run_script(
        "predict.py",
        f"checkpoint={run_dir / 'checkpoints' / 'best.pt'}",
        f"points={cloud}",
        f"out_dir={out}",
        threads=1,
    )
    answer = json.loads((out / "prediction.json").read_text())
    assert answer["count"] == len(points) == len(answer["labels"]) and sum(answer["classes"].values()) == len(
        points
    )
    assert (out / "labels.png").is_file()


def test_learch_train_says_a_missing_data_root_in_one_line(tmp_path):
    proc = run_script(
        "train.py",
        "task=ladar",
        "task.data.root=/nonexistent/scans",
        f"hydra.run.dir={tmp_path}",
        check=False,
        threads=1,
    )
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("error: task.data.root /nonexistent/scans"), (
        proc.stderr
    )


def test_the_fig_7_2_script_runs_small_and_writes_its_table(tmp_path):
    pytest.importorskip("cvxpy", reason="cvxpy (the qp extra) is not installed")
    out = tmp_path / "ladar.md"
    args = ["--seeds", "4", "--points", "3000", "--train-scenes", "1", "--test-scenes", "1", "--subset", "60"]
    run_script(
        "repro_ladar.py", *args, "--qp-iterations", "5", "--iterations", "2", "--out", str(out), threads=1
    )
    text = out.read_text()
    assert "| 4 | 60 / " in text and "| newton |" in text and "| subgradient |" in text
    assert "--seeds 4" in text and out.with_suffix(".png").is_file()
    assert (tmp_path / "ladar_scene.png").is_file()
