"""``core.task.build_task``: a task config instantiated and checked, the task's own errors passed through.

It lives in core (not apps) so that the Ray workers (``distributed``) build their tasks without importing an app.
"""

import pytest
from argmin_task import ArgminTask
from omegaconf import OmegaConf

from learch_torch.apps import common
from learch_torch.core.task import build_task


def test_a_task_config_builds_the_task():
    task = build_task(
        OmegaConf.create({"_target_": "argmin_task.ArgminTask", "candidates": 5}), "task=argmin"
    )
    assert isinstance(task, ArgminTask) and task.k == 5


def test_the_tasks_own_errors_come_through_unwrapped():
    with pytest.raises(TypeError, match="unexpected keyword argument 'colour'"):
        build_task({"_target_": "argmin_task.ArgminTask", "colour": "red"}, "task=argmin")


def test_an_object_that_is_no_task_is_refused_naming_where_it_came_from():
    with pytest.raises(
        TypeError, match=r"^task=bogus collections.OrderedDict does not implement the Task protocol"
    ):
        build_task({"_target_": "collections.OrderedDict"}, "task=bogus")


def test_the_apps_keep_the_same_function():
    assert common.build_task is build_task
