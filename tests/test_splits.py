"""One definition of the data splits (``learch_torch.core.splits``), used by every task."""

import importlib

import pytest

from learch_torch.core.splits import SPLITS, check_split


def test_splits_are_train_val_test_in_that_order():
    # The order seeds per-split random streams (``SPLITS.index(split)``), so it is part of every generated data set.
    assert SPLITS == ("train", "val", "test")


@pytest.mark.parametrize("split", ["train", "val", "test"])
def test_check_split_accepts_every_split(split):
    check_split(split)


@pytest.mark.parametrize("split", ["training", "", "TEST"])
def test_check_split_names_the_splits_and_the_bad_name(split):
    with pytest.raises(
        ValueError, match=r"^split must be one of \('train', 'val', 'test'\), got " + repr(split)
    ):
        check_split(split)


@pytest.mark.parametrize(
    "module",
    [
        "learch_torch.core.task",
        "learch_torch.tasks.grasp.folder",
        "learch_torch.tasks.arm.folder",
        "learch_torch.tasks.taxi.data",
    ],
)
def test_old_homes_of_splits_re_export_the_one_tuple(module):
    assert importlib.import_module(module).SPLITS is SPLITS


@pytest.mark.parametrize(
    "target",
    [
        "learch_torch.tasks.navigation.task.NavigationTask",
        "learch_torch.tasks.pedestrian.task.PedestrianTask",
    ],
)
def test_tasks_reject_an_unknown_split_with_the_one_message(target):
    module, name = target.rsplit(".", 1)
    cls = getattr(importlib.import_module(module), name)
    task = cls.__new__(cls)  # the split check comes first: no data is needed to reach it
    with pytest.raises(ValueError, match=r"^split must be one of \('train', 'val', 'test'\), got 'bogus'$"):
        task.records("bogus")
