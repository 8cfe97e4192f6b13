"""The pedestrian and taxi folder readers refuse bad files with one-line errors naming the file and the fix."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from learch_torch.tasks.data_config import finite_positive
from learch_torch.tasks.pedestrian.folder import read_split as read_pedestrian
from learch_torch.tasks.taxi.data import read_network
from learch_torch.tasks.taxi.data import read_split as read_trips

# a 2 x 2 grid of intersections 0-1 / 2-3, joined by two-way segments 0-1, 0-2, 1-3, 2-3
NETWORK = {
    "xy": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]],
    "indptr": [0, 2, 4, 6, 8],
    "head": [1, 2, 0, 3, 0, 3, 1, 2],
    "length": [1.0] * 8,
    "speed": [30.0] * 8,
    "category": [0] * 8,
    "lanes": [1] * 8,
    "road": [0, 1, 0, 2, 1, 3, 2, 3],
}


def pedestrian_folder(tmp_path: Path, cell_size: str = "0.15") -> Path:
    split = tmp_path / "train"
    split.mkdir(parents=True)
    cv2.imwrite(str(split / "a.png"), np.full((4, 4), 255, np.uint8))
    (split / "a.json").write_text(
        '{"cell_size": ' + cell_size + ', "tracks": [{"goal": [0, 1], "cells": [[0, 0], [0, 1]]}]}'
    )
    return tmp_path


def taxi_folder(tmp_path: Path, trips: object = None, **network: object) -> Path:
    (tmp_path / "network.json").write_text(json.dumps({**NETWORK, **network}))
    (tmp_path / "train.json").write_text(json.dumps({"trips": trips or [{"driver": 0, "nodes": [0, 1, 3]}]}))
    return tmp_path


def test_good_folders_read(tmp_path: Path) -> None:
    assert len(read_pedestrian(pedestrian_folder(tmp_path / "p"), "train")[0].tracks) == 1
    root = taxi_folder(tmp_path)
    assert read_trips(root, "train", read_network(root))[0][1].tolist() == [0, 1, 3]


@pytest.mark.parametrize("value", ["Infinity", "-Infinity", "NaN", "0", "-0.1", "true", '"0.15"'])
def test_pedestrian_cell_size_must_be_finite_positive(tmp_path: Path, value: str) -> None:
    with pytest.raises(ValueError, match=r"a\.json: cell_size must be a finite number of metres > 0, got"):
        read_pedestrian(pedestrian_folder(tmp_path, value), "train")


def test_pedestrian_json_without_png_is_refused(tmp_path: Path) -> None:
    root = pedestrian_folder(tmp_path)
    (root / "train" / "b.json").write_text((root / "train" / "a.json").read_text())
    with pytest.raises(
        FileNotFoundError, match=r"b\.json has no b\.png next to it: add its occupancy map or remove"
    ):
        read_pedestrian(root, "train")


def test_taxi_malformed_json_names_file_line_and_fix(tmp_path: Path) -> None:
    root = taxi_folder(tmp_path)
    (root / "train.json").write_text('{"trips": [\n{"driver": 0 "nodes": [0, 1]}]}')
    with pytest.raises(
        ValueError, match=r"train\.json: invalid JSON \(line 2 column 14: .*\); fix the file there"
    ):
        read_trips(root, "train", read_network(root))


def test_taxi_unknown_category_is_refused(tmp_path: Path) -> None:
    root = taxi_folder(tmp_path, category=[0, 0, 0, 7, 0, 0, 0, 0])
    with pytest.raises(
        ValueError, match=r"network\.json: category\[3\] = 7 must be in \[0, 3\); fix that segment"
    ):
        read_network(root)


def test_taxi_negative_length_is_refused(tmp_path: Path) -> None:
    root = taxi_folder(tmp_path, length=[1.0, -0.5, 1, 1, 1, 1, 1, 1])
    with pytest.raises(ValueError, match=r"network\.json: length\[1\] = -0\.5 must be a finite number >= 0"):
        read_network(root)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("head", [1, 2, 0, 3, 0, 9, 1, 2], r"head\[5\] = 9 must be an intersection in \[0, 4\)"),
        ("speed", [30.0] * 7 + [0.0], r"speed\[7\] = 0\.0 must be a finite number > 0"),
        ("lanes", [1] * 7 + [0], r"lanes\[7\] = 0 must be >= 1"),
        ("indptr", [0, 2, 4, 6, 9], r"indptr must be 5 non-decreasing offsets from 0 to 8"),
        ("road", [0, 1], r"road must have one entry per segment \(8, as head\)"),
    ],
)
def test_taxi_inconsistent_network_is_refused(tmp_path: Path, field: str, value: list, match: str) -> None:
    with pytest.raises(ValueError, match=r"network\.json: " + match):
        read_network(taxi_folder(tmp_path, **{field: value}))


@pytest.mark.parametrize("trip", [[0, 1, 3], {"driver": "x", "nodes": [0, 1]}, {"driver": 0}])
def test_taxi_trip_that_is_not_an_object_is_refused(tmp_path: Path, trip: object) -> None:
    root = taxi_folder(tmp_path, trips=[trip])
    with pytest.raises(
        ValueError, match=r'train\.json: trip 0 must be \{"driver": d, "nodes": \[v0, \.\.\., destination\]\}'
    ):
        read_trips(root, "train", read_network(root))


@pytest.mark.parametrize("value", [0, -1, float("inf"), float("nan"), True, "1"])
def test_finite_positive_refuses(value: object) -> None:
    with pytest.raises(ValueError, match=r"task\.data\.fps must be a finite number > 0, got"):
        finite_positive(value, "task.data.fps")
    assert finite_positive(2, "x") == 2.0
