"""The shared ``task.data`` parsing of every task: unknown keys get a one-line error naming them."""

import pytest

from learch_torch.tasks.data_config import parse_data_config
from learch_torch.tasks.navigation import GeneratedData, NavigationTask


def test_root_and_generated_fields_are_parsed():
    root, gen = parse_data_config({"root": "/d", "generated": {"size": 32}}, GeneratedData)
    assert root == "/d" and gen == GeneratedData(size=32)
    assert parse_data_config(None, GeneratedData) == (None, GeneratedData())


def test_unknown_keys_are_named():
    with pytest.raises(ValueError, match=r"task.data has unknown keys \['rot'\]"):
        NavigationTask(data={"rot": "/d"})
    with pytest.raises(ValueError, match=r"task.data.generated has unknown keys \['sise'\]"):
        NavigationTask(data={"generated": {"sise": 3}})
