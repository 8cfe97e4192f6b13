"""tasks/base.py and the checks next to it: split counts and streams, the record cache, query checks, JSON files."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from learch_torch.tasks import base
from learch_torch.tasks.common.files import read_json
from learch_torch.tasks.data_config import check_choice, check_keys, parse_data_config, parse_fields


@dataclass
class Gen(base.GeneratedSplits):
    num_train: int = 3
    num_val: int = 1
    num_test: int = 2
    seed: int = 5


class Format:
    def __init__(self) -> None:
        self.reads: list[str] = []

    def read_split(self, root, split):
        self.reads.append(split)
        return [f"{root}/{split}/a"]


class Toy(base.CachedRecords[str]):
    def __init__(self, root=None) -> None:
        self.root, self.data_format, self.generated, self.made = root, Format(), Gen(), []

    def generate_split(self, split):
        self.made.append(split)
        return [f"{split}{i}" for i in range(self.generated.count(split))]


class AllAtOnce(Toy):
    """Generates every split in one go (as the pedestrian task's one simulated office); reads a fixed folder."""

    def record_root(self):
        return "/shipped" if self.root == "example" else None

    def generate_all(self):
        self.made.append("all")
        return self.generated.in_order([f"t{i}" for i in range(6)])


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


def test_rng_is_the_split_stream_seed_split_index_salt():
    gen = Gen()
    for k, split in enumerate(("train", "val", "test")):
        want = np.random.default_rng([5, k, 7]).random(4)
        np.testing.assert_array_equal(gen.rng(split, 7).random(4), want)  # bit-identical
    np.testing.assert_array_equal(gen.rng("val").random(3), np.random.default_rng([5, 1]).random(3))


def test_in_order_and_generate_all_fill_every_split_at_once():
    assert Gen().in_order(list("abcdefg")) == {"train": ["a", "b", "c"], "val": ["d"], "test": ["e", "f"]}
    toy = AllAtOnce()
    assert toy.records("val") == ["t3"] and toy.records("test") == ["t4", "t5"]
    assert toy.records("train") == ["t0", "t1", "t2"] and toy.made == ["all"]
    shipped = AllAtOnce(root="example")
    assert shipped.records("train") == ["/shipped/train/a"] and shipped.made == []


def test_check_query_names_missing_and_unknown_keys():
    keys = ("image", "start", "goal")
    base.check_query({"image": "a.png", "start": [0, 0], "goal": [1, 1]}, keys, "image=IMG.png", keys, "toy")
    with pytest.raises(
        ValueError, match=r"^the query lacks \['start'\]: give image=IMG\.png, or queries=Q\.json$"
    ):
        base.check_query({"image": "a.png", "start": None, "goal": [1, 1]}, keys, "image=IMG.png")
    with pytest.raises(
        ValueError, match=r"unknown query keys \['seed'\]; a toy query has \['image', 'start', 'goal'\]"
    ):
        base.check_query({"image": "a", "start": 1, "goal": 2, "seed": 0}, keys, "image=IMG.png", keys, "toy")
    base.check_query(
        {"image": "a", "start": 1, "goal": 2, "seed": 0}, keys, "image=IMG.png"
    )  # extras unchecked


def test_query_values_pairs_integers_and_paths(tmp_path):
    assert base.query_int_pair([3, np.int64(4)], "goal") == (3, 4) and base.query_int_pair(
        np.array([1, 2]), "s"
    ) == (
        1,
        2,
    )
    for bad in ([1], [1.0, 2], [True, 1], "1,2"):
        with pytest.raises(ValueError, match=r"goal must be \[row,col\] with two integers, got"):
            base.query_int_pair(bad, "goal")
    assert base.query_int(None, "horizon", 1, 20) == 20 and base.query_int(0, "steps", 0, 5) == 0
    with pytest.raises(ValueError, match=r"^horizon must be a positive integer, got 0$"):
        base.query_int(0, "horizon", 1, 20)
    with pytest.raises(ValueError, match=r"^steps must be a non-negative integer, got 1\.5$"):
        base.query_int(1.5, "steps", 0, 0)
    (tmp_path / "m.png").write_bytes(b"")
    assert base.query_path("m.png", tmp_path) == tmp_path / "m.png"
    assert (
        str(base.query_path("other.png", tmp_path)) == "other.png"
        and str(base.query_path("m.png", None)) == "m.png"
    )


def test_split_folder_and_read_json(tmp_path):
    written = {}

    def write(root, split, records):
        written[split] = records
        return tmp_path

    folder = base.SplitFolder(lambda root, split: [f"{root}:{split}"], write)
    assert folder.read_split("r", "val") == ["r:val"]
    assert folder.write_split("r", "test", ("x", "y")) == tmp_path and written == {"test": ["x", "y"]}
    (tmp_path / "ok.json").write_text(json.dumps({"a": 1}))
    (tmp_path / "bad.json").write_text("{nope")
    assert read_json(tmp_path / "ok.json", "missing") == {"a": 1}
    with pytest.raises(FileNotFoundError, match="^no.json is missing: it lists things$"):
        read_json(tmp_path / "no.json", "no.json is missing: it lists things")
    with pytest.raises(ValueError, match=r"bad\.json: invalid JSON \("):
        read_json(tmp_path / "bad.json", "missing")


def test_config_keys_fields_and_choices():
    assert check_keys(None, ("a",), "task.fit") == {} and check_keys({"a": 1}, ("a", "b"), "task.fit") == {
        "a": 1
    }
    with pytest.raises(ValueError, match=r"^task.fit has unknown keys \['c'\]; known: \['a', 'b'\]$"):
        check_keys({"c": 1}, ("b", "a"), "task.fit")
    assert parse_fields(Gen, {"num_val": 4}, "task.x") == Gen(num_val=4)
    with pytest.raises(ValueError, match=r"task.x has unknown keys \['nmu_val'\]"):
        parse_fields(Gen, {"nmu_val": 4}, "task.x")
    assert check_choice("iohc", ("gibbs", "iohc"), "task.model") == "iohc"
    with pytest.raises(ValueError, match=r"^task.model must be one of \('gibbs', 'iohc'\), got 'markov'$"):
        check_choice("markov", ("gibbs", "iohc"), "task.model")
    with pytest.raises(
        ValueError, match=r"task.data has unknown keys \['src'\]; expected root, source and generated"
    ):
        parse_data_config({"src": 1}, Gen, extra=("source",))
    assert parse_data_config({"source": "x", "generated": {"seed": 2}}, Gen, extra=("source",)) == (
        None,
        Gen(seed=2),
    )
