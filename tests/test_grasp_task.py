"""The grasp task through the Task protocol: examples, folder format and its errors, training, prediction."""

import json

import numpy as np
import pytest
import torch

from learch_torch.core.learners import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.task import check_task
from learch_torch.core.trainer import Trainer
from learch_torch.tasks.grasp import GraspTask
from learch_torch.tasks.grasp.loss import fingertip_loss

SMALL = {
    "preshapes": {"rolls": 4, "spreads": 3, "standoffs": 2},
    "voxel": 0.006,
    "rays": {"tip_rings": 1, "tip_ring_size": 4, "palm_grid": 2, "palm_cone": 4},
    "pca_dim": 5,
    "expert": {"candidates": 24},
    "contact_features": False,
}


def small_task(cache_dir=None, **data):
    gen = {"num_train": 2, "num_val": 1, "num_test": 1, "approaches_per_object": 1, "seed": 3}
    return GraspTask(data={"generated": gen, **data}, cache_dir=cache_dir, **SMALL)


@pytest.fixture(scope="module")
def task():
    return small_task()


@pytest.fixture(scope="module")
def folder(task, tmp_path_factory):
    root = tmp_path_factory.mktemp("grasp")
    for split in ("train", "val", "test"):
        task.data_format.write_split(root, split, task.records(split))
    return root


def test_examples_are_argmin_problems_with_the_eq_6_3_loss(task):
    check_task(task)
    ex = task.examples("train")
    assert len(ex) == 2 and ex.dim == 5 and ex[0].num_elements == 24 and len(ex.blocks) == 1
    e = ex[0]
    g = e.info["grasps"]
    want = task.loss_scale * fingertip_loss(g.tips[e.demo.indices[0]].double(), g.tips.double()).numpy()
    np.testing.assert_allclose(e.loss, want)
    assert e.loss[e.demo.indices[0]] == 0.0
    assert e.planner.plan(np.arange(24.0) + 1).path[0] == 0


def test_folder_round_trip_gives_the_same_examples(task, folder):
    again = small_task(root=str(folder))
    a, b = task.examples("train"), again.examples("train")
    assert [x.demo.indices[0] for x in a] == [x.demo.indices[0] for x in b]
    assert again.records("train")[0].expert["epsilon"] == task.records("train")[0].expert["epsilon"]


def test_folder_errors_name_the_file_and_key(folder, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(folder, bad)
    meta = sorted(p for p in (bad / "train").glob("*.json") if not p.name.endswith(".expert.json"))[0]
    doc = json.loads(meta.read_text())
    doc["grasps"][0]["approach"] = [0, 0, 0]
    meta.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=rf"{meta.name} grasps\[0\]: approach is the zero vector"):
        small_task(root=str(bad)).records("train")
    doc["grasps"][0]["approach"] = [1, 0, 0]
    doc["grasps"][0]["spread"] = 5.0
    meta.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=rf"{meta.stem}.json grasps\[0\]: spread 5.0 rad lies outside"):
        small_task(root=str(bad)).records("train")
    del doc["grasps"][0]["roll"]
    meta.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"missing \['roll'\]"):
        small_task(root=str(bad)).records("train")
    meta.unlink()
    with pytest.raises(FileNotFoundError, match="has no grasps file"):
        small_task(root=str(bad)).records("train")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        small_task(root=str(tmp_path / "none")).records("train")


def test_train_metrics_render_and_predict_from_the_pca_state(task, folder):
    torch.manual_seed(0)
    learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor(hidden=3, members=2, steps=20), novelty=0.0)
    res = Trainer(iterations=2, checkpoint_dir="", progress=False).fit(
        learner, task.examples("train"), task.examples("val"), hooks=task
    )
    last = res.history[-1]
    assert {"val/fingertip_loss_cm", "val/force_closure", "train/objective"} <= set(last)
    val = task.examples("val")
    img = task.render(val[0], np.ones(24), None, val[0].planner.plan(np.ones(24)))
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    # a fresh task given only the PCA state predicts on a mesh file without touching its training data
    fresh = small_task(root=str(folder / "missing"))
    fresh.load_state_dict(task.state_dict())
    mesh = sorted((folder / "test").glob("*.obj"))[0]
    pred = fresh.predict(res.model, {"object": mesh.name, "approach": [0, 0, -1]}, base_dir=folder / "test")
    a = pred.answer
    assert set(a) >= {"preshape", "joints", "fingertips", "contacts", "force_closure", "cell"}
    assert len(a["joints"]) == 8 and np.asarray(a["fingertips"]).shape == (3, 3)
    assert 0 <= a["cell"] < 24 and pred.pictures["grasp"].dtype == np.uint8
    json.dumps(a)
    with pytest.raises(ValueError, match="approach is the zero vector"):
        fresh.predict(res.model, {"object": str(mesh), "approach": [0, 0, 0]})
    with pytest.raises(ValueError, match=r"the query lacks \['approach'\]"):
        fresh.predict(res.model, {"object": str(mesh)})


def test_the_disk_cache_returns_the_same_examples_without_simulating(tmp_path, monkeypatch):
    import learch_torch.tasks.grasp.task as grasp_task

    first = small_task(cache_dir=str(tmp_path / "cache"))
    a = first.examples("train")
    assert len(list((tmp_path / "cache").glob("*.pt"))) == 6  # 2 simulations, their 2 ray features, 2 choices

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated although the cache holds it")

    monkeypatch.setattr(grasp_task, "simulate_grasps", no_simulation)
    monkeypatch.setattr(grasp_task, "ray_features", no_simulation)
    again = small_task(cache_dir=str(tmp_path / "cache"))
    monkeypatch.setattr(again, "choose", no_simulation)
    b = again.examples("train")
    torch.testing.assert_close(a.blocks[0], b.blocks[0])
    assert [x.demo.indices[0] for x in a] == [x.demo.indices[0] for x in b]
    np.testing.assert_array_equal(a[1].loss, b[1].loss)
    # a setting that changes the simulation changes its key (a finer voxel simulates again) ...
    other = small_task(cache_dir=str(tmp_path / "cache"))
    other.voxel = 0.005
    with pytest.raises(AssertionError, match="simulated although"):
        other.examples("train")
    # ... and other rays recompute only the features, reusing the configurations and the expert's choices
    calls = []
    monkeypatch.setattr(grasp_task, "ray_features", lambda *a, **k: calls.append(1) or torch.zeros(24, 3))
    rays = GraspTask(
        data={
            "generated": {"num_train": 2, "num_val": 1, "num_test": 1, "approaches_per_object": 1, "seed": 3}
        },
        cache_dir=str(tmp_path / "cache"),
        **{
            **SMALL,
            "rays": {"tip_rings": 0, "tip_ring_size": 4, "palm_grid": 1, "palm_cone": 0},
            "pca_dim": 2,
        },
    )
    monkeypatch.setattr(rays, "choose", no_simulation)
    assert rays.examples("train").dim == 2 and len(calls) == 2


def test_the_fixed_cell_baseline_is_the_cell_of_least_mean_train_loss_by_brute_force():
    from types import SimpleNamespace

    rng = np.random.default_rng(3)
    train = [SimpleNamespace(info={"tip_loss": rng.uniform(0, 0.2, 50)}) for _ in range(7)]
    best = min(range(50), key=lambda c: sum(ex.info["tip_loss"][c] for ex in train))
    task = GraspTask.__new__(GraspTask)  # fixed_cell() reads only the examples
    costs = task.fixed_cell(train, [None, None, None])
    assert len(costs) == 3 and all(int(np.argmin(c)) == best for c in costs)
    assert all(np.unique(c).size == 50 for c in costs)  # a strict ranking: the next best cell is defined
