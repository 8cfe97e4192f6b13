"""Exponentiated LEARCH whose regressor sees pixels (regressor=cnn, task.features=pixels): grid shapes reach the
examples, impulses carry the patches the full-map network sees, training lowers the objective, and a run trains,
evaluates and predicts through the real command line with the same costs as the checkpoint it saved."""

import json

import cv2
import numpy as np
import pytest
import torch
from argmin_task import ArgminTask
from cli_runner import run_tools

from learch_torch.apps.common import load_trained
from learch_torch.core import ExponentiatedLearch, StepSize, Trainer
from learch_torch.core.conv import CNNRegressor
from learch_torch.core.cost_function import Standardizer
from learch_torch.core.example import ExampleSet, take_shard
from learch_torch.core.impulses import build_impulses
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.planning import Visitation
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.world import generate_world

TINY = {"generated": {"num_train": 3, "num_val": 1, "num_test": 1, "size": 24, "paths_per_map": 2, "seed": 5}}


def test_navigation_blocks_know_their_grid_and_shards_keep_it():
    task = NavigationTask(data=TINY, features="pixels")
    train = task.examples("train")
    assert train.dim == 3 and train.shapes == [(24, 24)] * 3
    assert torch.equal(
        train.blocks[0].reshape(24, 24, 3), torch.from_numpy(train[0].info["image"] / 255.0).float()
    )
    assert take_shard(train, 1, 2).examples.shapes == [(24, 24)]
    with pytest.raises(ValueError, match=r"grid shape \(5, 5\) does not hold its 576 rows"):
        ExampleSet(train.blocks, list(train), train.block_of, train.offsets, [(5, 5)] * 3)
    with pytest.raises(ValueError, match="task.features must be one of"):
        NavigationTask(data=TINY, features="rgb")


def test_impulse_patches_are_the_standardised_map_around_each_cell():
    task = NavigationTask(data=TINY, features="pixels")
    train = task.examples("train")
    std = Standardizer.fit(train.blocks)
    ex = train[0]
    plan = Visitation(np.array([0, 23, 24 * 23 + 5, 300]), np.ones(4))
    imp = build_impulses([ex], [plan], transform=std, patch=5)
    bands = ((ex.features - std.mean) / std.std).numpy().reshape(24, 24, 3)
    padded = np.pad(bands, ((2, 2), (2, 2), (0, 0)), mode="edge")
    for k, e in enumerate(imp.element):
        r, c = divmod(int(e), 24)
        assert np.allclose(
            imp.features[k].numpy(), padded[r : r + 5, c : c + 5].transpose(2, 0, 1), atol=1e-6
        )


def test_learch_with_the_cnn_lowers_the_training_objective(one_torch_thread):
    task = NavigationTask(data=TINY, features="pixels")
    learner = ExponentiatedLearch(
        regressor=CNNRegressor(members=2, width=6, steps=40, max_samples=512), step_size=StepSize("sqrt", 1.0)
    )
    result = Trainer(iterations=4, checkpoint_dir="", progress=False).fit(
        learner, task.examples("train"), task.examples("val"), hooks=task
    )
    objective = [row["train/objective"] for row in result.history if "train/objective" in row]
    assert objective[-1] < 0.7 * objective[0], objective
    assert all(np.isfinite(row["fit/loss"]) for row in result.history[1:])
    # the library's evaluation helper hands each block's grid shape to a convolutional model
    from learch_torch.core.evaluation import example_costs

    test = task.examples("val")
    model = result.model
    costs = example_costs(test, model.score, model.costs_from_score)
    expected = model.costs(test.blocks[0], shape=test.shapes[0]).cpu().numpy()
    np.testing.assert_allclose(costs[0], expected[test.offsets[0] : test.offsets[0] + len(costs[0])])


def test_a_task_without_grids_gets_a_one_line_error():
    task = ArgminTask(n={"train": 6, "val": 2, "test": 2})
    learner = ExponentiatedLearch(regressor=CNNRegressor(members=1, steps=2), novelty=0.0)
    with pytest.raises(ValueError, match=r"regressor=cnn needs features on an image grid"):
        Trainer(iterations=1, checkpoint_dir="", progress=False).fit(
            learner, task.examples("train"), task.examples("val")
        )


def test_train_evaluate_predict_through_the_cli_give_the_checkpoints_costs(tmp_path):
    image = generate_world(40, np.random.default_rng(7)).image
    cv2.imwrite(str(tmp_path / "map.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    run = tmp_path / "run"
    best, last = run / "checkpoints" / "best.pt", run / "checkpoints" / "last.pt"
    small = [
        "regressor=cnn",
        "task.features=pixels",
        "trainer.iterations=2",
        "regressor.members=2",
        "regressor.width=4",
        "regressor.steps=40",
        "regressor.max_samples=512",
        "regressor.tile=16",
        "task.data.generated.num_train=2",
        "task.data.generated.num_val=1",
        "task.data.generated.num_test=1",
        "task.data.generated.size=24",
        "trainer.threads=1",
        "logger=none",
    ]
    jobs = [
        ("train", [*small, f"hydra.run.dir={run}"], tmp_path),
        ("evaluate", [f"checkpoint={best}", "split=val"], tmp_path),
        ("evaluate", [f"checkpoint={last}", "split=val"], tmp_path),
        (
            "predict",
            [f"checkpoint={best}", "image=map.png", "start=[1,2]", "goal=[37,35]", "out_dir=pred"],
            tmp_path,
        ),
    ]
    trained, *evaluated, predicted = run_tools(jobs, tmp_path / "jobs.json")
    for r in (trained, *evaluated, predicted):
        assert r["rc"] == 0, r["stderr"]
    for path, result in zip(
        (best, last), evaluated, strict=True
    ):  # the whole-map evaluation of the checkpoint
        ck = load_checkpoint(path)  # weights_only=True
        assert ck["config"]["regressor"]["_target_"].endswith("CNNRegressor")
        recorded = next(row for row in ck["history"] if row["iteration"] == ck["iteration"])
        metrics = json.loads(result["stdout"][result["stdout"].index("{") :])
        assert np.isclose(metrics["objective"], recorded["val/objective"], rtol=1e-6), (metrics, recorded)
    assert [t["fn"]["kind"] for t in ck["model"]["terms"]] == ["ConvEnsemble"] * 2  # last.pt
    model = load_trained(str(best))
    costs = model.task.cost_map(model.model, image)
    assert costs.shape == (40, 40) and np.all(np.isfinite(costs)) and np.all(costs > 0)
    plan = model.task.plan_image(model.model, image, (1, 2), (37, 35))
    answer = json.loads((tmp_path / "pred" / "prediction.json").read_text())
    # the child ran with one torch thread, this process with more: float32 convolutions agree to rounding
    assert np.isclose(answer["cost"], plan["cost"], rtol=1e-6), (answer["cost"], plan["cost"])
    assert answer["path"][0] == [1, 2] and answer["path"][-1] == [37, 35]


def test_the_ray_backend_is_refused_in_one_line():
    learner = ExponentiatedLearch(regressor=CNNRegressor())
    assert learner.receptive_field == 7
    with pytest.raises(
        ValueError, match="regressor=cnn trains in one process only: use trainer.backend=local"
    ):
        learner.shard_settings(None)
