"""Prediction on large images (docs/cli.md): costs evaluated in tiles equal the untiled ones, and the pictures mark
what they show (paths in their colours, start and goal, legend, colour bar, title) at any image size."""

from __future__ import annotations

import numpy as np
import pytest

from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.planning import astar
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.features import feature_halo, feature_tiles, image_features
from learch_torch.tasks.navigation.render import DEMO, PLAN, costmap_picture, overlay
from learch_torch.tasks.navigation.world import generate_world


@pytest.fixture(scope="module")
def trained():
    task = NavigationTask(
        data={"generated": {"num_train": 2, "num_val": 0, "num_test": 0, "size": 32, "paths_per_map": 2}},
        loss_scale=0.1,
        tile=16,
    )
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=2, hidden=6, steps=30),
        step_size=StepSize("sqrt", 1.0),
        novelty=0.0,
    )
    res = Trainer(iterations=3, checkpoint_dir="", progress=False, train_metrics=False, threads=1).fit(
        learner, task.examples("train")
    )
    return task, res.model


def test_tiled_features_equal_the_whole_image_features():
    image = np.ascontiguousarray(generate_world(96, np.random.default_rng(2)).image[:83, 5:90])  # odd sizes
    whole = image_features(image)
    tiled = np.empty_like(whole)
    n = 0
    for rows, cols, f in feature_tiles(image, tile=16):
        tiled[rows, cols] = f
        n += 1
    assert n == 6 * 6
    np.testing.assert_allclose(tiled, whole, rtol=0, atol=1e-6)
    assert feature_halo() == 48 and feature_halo([1.0]) == 16


def test_tiled_cost_map_and_plan_equal_the_untiled_ones(trained, one_torch_thread):
    task, model = trained
    image = generate_world(80, np.random.default_rng(5)).image
    untiled = model.costs(task.featurize(image)).numpy().reshape(80, 80)
    tiled = task.cost_map(model, image)
    np.testing.assert_allclose(tiled, untiled, rtol=1e-12, atol=0)
    a = astar(untiled, (1, 2), (77, 70))
    b = task.plan_image(model, image, (1, 2), (77, 70))
    np.testing.assert_array_equal(b["path"], a.path)
    assert b["cost"] == pytest.approx(a.cost, rel=1e-12)


def test_long_predictions_show_progress(trained, capsys):
    task, model = trained
    task.cost_map(model, generate_world(40, np.random.default_rng(1)).image, progress=True)
    assert "costs 40x40" in capsys.readouterr().err


def _has(img: np.ndarray, colour) -> bool:
    return bool(np.any(np.all(img == np.asarray(colour, np.uint8), axis=-1)))


def test_overlay_marks_paths_ends_and_carries_legend_and_title():
    rng = np.random.default_rng(0)
    image = generate_world(32, rng).image
    costs = rng.uniform(1, 10, (32, 32))
    demo = np.array([[0, 0], [1, 1], [2, 2], [3, 3], [4, 4]])
    plan = np.array([[0, 0], [0, 1], [1, 2], [2, 3], [3, 4], [4, 4]])
    pic = overlay(image, costs, demo, None, plan, title="cost 1.0; cost ratio 1.070")
    assert pic.dtype == np.uint8 and pic.shape[2] == 3
    scale = 384 // 32
    assert pic.shape[0] > 32 * scale and pic.shape[1] > 2 * 32 * scale  # title, legend and colour bar around
    assert _has(pic, DEMO) and _has(pic, PLAN)
    bare = overlay(image, costs, title="cost 1.0")
    assert not _has(bare, PLAN)
    assert image.sum() == generate_world(32, np.random.default_rng(0)).image.sum()  # input left untouched


def test_pictures_of_large_maps_are_reduced_with_visible_paths():
    costs = np.ones((2000, 1500))
    path = np.stack([np.arange(1500), np.arange(1500)], axis=1)
    pic = costmap_picture(costs, path, title="large")
    assert max(pic.shape[:2]) < 1300  # one panel of at most 1024 pixels, plus the bar and text
    assert _has(pic, PLAN)
