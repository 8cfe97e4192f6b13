"""tasks/base.py: the split counts of generated data and the per-split record cache that tasks share."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from learch_torch.tasks.base import CachedRecords, GeneratedSplits


@dataclass
class Gen(GeneratedSplits):
    num_train: int = 3
    num_val: int = 1
    num_test: int = 2


class Format:
    def __init__(self) -> None:
        self.reads: list[str] = []

    def read_split(self, root, split):
        self.reads.append(split)
        return [f"{root}/{split}/a"]


class Toy(CachedRecords[str]):
    def __init__(self, root=None) -> None:
        self.root, self.data_format, self.generated, self.made = root, Format(), Gen(), []

    def generate_split(self, split):
        self.made.append(split)
        return [f"{split}{i}" for i in range(self.generated.count(split))]


def test_generated_counts_and_records_read_or_generated_once_per_split():
    assert [Gen().count(s) for s in ("train", "val", "test")] == [3, 1, 2]
    toy = Toy()
    assert toy.records("train") == ["train0", "train1", "train2"] and toy.records("train") is toy.records(
        "train"
    )
    toy.records("test")
    assert toy.made == ["train", "test"]
    read = Toy(root="/d")
    assert read.records("val") == ["/d/val/a"] and read.records("val") == ["/d/val/a"]
    assert read.data_format.reads == ["val"] and read.made == []
    with pytest.raises(ValueError, match="split must be one of"):
        toy.records("dev")
