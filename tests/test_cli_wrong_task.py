"""Data that does not fit the checkpoint is named for what it is: another task's data (the task it is and the
task the checkpoint was trained for), a split that is missing (with the splits that exist), and a query image
far from the training images' scale (a ``note:`` line in learch-predict)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from cli_runner import SMALL, one_error, run_tools

from learch_torch.apps.common import data_mismatch
from learch_torch.core.task import HasScaleNote
from learch_torch.tasks import footstep, navigation
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.folder import write_split as write_navigation
from learch_torch.tasks.navigation.scale import scale_note, training_image_sizes

NAV = {"_target_": "learch_torch.tasks.navigation.NavigationTask", "data": {"root": None}}
TASKS = {
    "footstep": {"_target_": "learch_torch.tasks.footstep.FootstepTask", "device": "cpu"},
    "navigation": NAV,
}


def _footstep(root):
    gen = footstep.GeneratedData(
        num_train=1, num_val=1, num_test=0, sequences_per_board=1, length=1.2, width=0.8, max_steps=8, seed=5
    )
    for split in ("train", "val"):
        footstep.write_split(root, split, footstep.generate_split(gen, split))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wrong_task")
    nav, steps = tmp / "nav", tmp / "steps"
    gen = navigation.GeneratedData(num_train=1, num_val=1, num_test=0, size=16, paths_per_map=1, seed=3)
    for split in ("train", "val"):
        write_navigation(nav, split, navigation.generate_split(gen, split))
    _footstep(steps)
    image = next((nav / "val").glob("*.png"))
    big = tmp / "big.png"
    cv2.imwrite(str(big), cv2.resize(cv2.imread(str(image)), (64, 64), interpolation=cv2.INTER_NEAREST))
    ck = tmp / "run" / "checkpoints" / "best.pt"
    query = [f"checkpoint={ck}", "start=[1,1]", "goal=[9,9]"]
    jobs = [
        (
            "train",
            [f"task.data.root={nav}", "trainer.iterations=1", *SMALL, f"hydra.run.dir={tmp / 'run'}"],
            tmp,
        ),
        ("evaluate", [f"checkpoint={ck}", f"task.data.root={steps}", "split=val"], tmp),
        ("evaluate", [f"checkpoint={ck}"], tmp),  # the default split=test; the data have train/ and val/
        ("predict", [*query, f"image={big}", f"out_dir={tmp / 'p1'}"], tmp),
        ("predict", [*query, f"image={image}", f"out_dir={tmp / 'p2'}"], tmp),
    ]
    names = ("train", "footstep_data", "no_test", "big", "same")
    return dict(zip(names, run_tools(jobs, tmp / "jobs.json"), strict=True)), {
        "ck": ck,
        "steps": steps,
        "nav": nav,
    }


def test_a_navigation_checkpoint_on_footstep_data_names_both_tasks(runs):
    results, ctx = runs
    assert results["train"]["rc"] == 0, results["train"]["stderr"]
    line = one_error(results["footstep_data"])
    assert (
        f"checkpoint {ctx['ck']} is a navigation model; the data under {ctx['steps'].resolve()} is footstep data"
        in line
    )
    assert "1 record in train/" in line


def test_a_missing_split_names_the_splits_that_exist(runs):
    line = one_error(runs[0]["no_test"])
    assert (
        line
        == f"error: {runs[1]['nav'].resolve()} has no test/ folder (split=test); its splits: train, val: give split=val"
    )


def test_an_image_far_from_the_training_scale_gets_one_note(runs):
    results, _ = runs
    assert results["big"]["rc"] == 0 and results["same"]["rc"] == 0, results["big"]["stderr"]
    notes = [ln for ln in results["big"]["stderr"].splitlines() if ln.startswith("note: ")]
    assert notes == [
        "note: big.png is 64x64 pixels, 4 times the side of the training images (16x16); the features are measured "
        "in pixels, so if its metres per pixel differ from the training images', resample it to theirs"
    ]
    assert "pixels" not in results["same"]["stderr"]


def test_where_the_data_cannot_tell_the_checkpoints_task_is_named(tmp_path):
    (tmp_path / "val").mkdir()
    exc = data_mismatch(ValueError("val holds nothing"), "ck.pt", NAV, tmp_path, "val", TASKS)
    assert (
        str(exc)
        == f"val holds nothing (checkpoint ck.pt was trained for task=navigation: is {tmp_path} navigation data?)"
    )
    same = ValueError("generated")
    assert data_mismatch(same, "ck.pt", NAV, None, "val", TASKS) is same


def test_scale_note_needs_a_known_training_size(tmp_path):
    img = tmp_path / "a.png"
    cv2.imwrite(str(img), np.zeros((40, 40, 3), np.uint8))
    note = scale_note(training_image_sizes(None, 128), {"image": str(img)})
    assert (
        note is not None
        and "a.png is 40x40 pixels, 0.31 times the side of the training images (128x128)" in note
    )
    assert training_image_sizes(tmp_path / "gone", 128) == [] and scale_note([], {"image": str(img)}) is None
    assert scale_note(training_image_sizes(None, 64), {"image": str(img)}) is None  # 0.63: within a factor 2
    task = NavigationTask(data={"generated": {"size": 128}})  # the hook learch-predict calls
    assert isinstance(task, HasScaleNote) and task.scale_note({"image": "a.png"}, tmp_path) == note
