"""Footstep data: generated boards, the expert's walks, and the folder format with its errors."""

import json

import numpy as np
import pytest

from learch_torch.tasks.footstep import FootstepTask, GeneratedData, generate_split, read_split, write_split
from learch_torch.tasks.footstep.terrain import TerrainConfig, generate_board

TINY = {
    "num_train": 1,
    "num_val": 1,
    "num_test": 0,
    "sequences_per_board": 1,
    "length": 1.2,
    "width": 0.8,
    "max_steps": 12,
}


def test_boards_are_seeded_and_have_rocks_slopes_or_steps():
    a = generate_board(np.random.default_rng(0))
    b = generate_board(np.random.default_rng(0))
    # the work a board takes is its size (1.5 x 3 m at 1 cm) and its sections; no clock is read
    assert a.heights.shape == (150, 300) and a.heights.dtype == np.float32
    assert a.sections == b.sections
    assert all(s[2] == t[1] for s, t in zip(a.sections[:-1], a.sections[1:], strict=True))  # contiguous
    np.testing.assert_array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, generate_board(np.random.default_rng(1)).heights)
    assert np.abs(a.heights[:, :40]).max() < 0.02  # the start is flat ground
    kinds = {k for s in range(12) for k, *_ in generate_board(np.random.default_rng(s)).sections}
    assert {"rocky", "slope", "step"} <= kinds
    cfg = TerrainConfig(weights=(1, 0, 0, 0))
    rocky = generate_board(np.random.default_rng(2), cfg).heights[:, 60:240]
    assert 0.015 < np.percentile(rocky, 90) < 0.09  # rocks centimetres high, with cracks and gaps below


def test_expert_walks_cross_the_board_within_its_limits():
    recs = generate_split(GeneratedData(num_train=1, sequences_per_board=1), "train")
    seq = recs[0].sequences[0]
    start = seq[0].stance.mean(0)
    end = seq[-1].stance.mean(0)
    assert start[0] == pytest.approx(0.2, abs=0.01) and end[0] > 2.6  # walked from one end to the other
    assert [s.foot for s in seq[:6]] == [0, 1, 2, 3, 0, 1]  # the crawl order LH, LF, RH, RF
    for a, b in zip(
        seq[:-1], seq[1:], strict=True
    ):  # each stance is the previous one with the chosen foothold
        moved = a.stance.copy()
        moved[a.foot] = a.chosen
        np.testing.assert_allclose(b.stance, moved)


def test_folder_round_trip(tmp_path):
    recs = generate_split(GeneratedData(**TINY), "train")
    write_split(tmp_path, "train", recs)
    back = read_split(tmp_path, "train", 0.01)
    assert [r.name for r in back] == [r.name for r in recs] and back[0].expert == recs[0].expert
    np.testing.assert_array_equal(back[0].heights, recs[0].heights)
    a, b = recs[0].sequences[0][3], back[0].sequences[0][3]
    np.testing.assert_allclose(b.stance, a.stance, atol=1e-6)
    assert (b.foot, b.heading) == (a.foot, pytest.approx(a.heading, abs=1e-6))


def _write(tmp_path, step=None, cell_size=0.01, heights=None):
    folder = tmp_path / "train"
    folder.mkdir(exist_ok=True)
    np.save(folder / "b.npy", np.zeros((50, 80), np.float32) if heights is None else heights)
    good = {
        "stance": [[0.2, 0.3], [0.4, 0.3], [0.2, 0.15], [0.4, 0.15]],
        "heading": 0.0,
        "foot": 0,
        "chosen": [0.3, 0.3],
    }
    doc = {"cell_size": cell_size, "sequences": [[{**good, **(step or {})}]]}
    (folder / "b.json").write_text(json.dumps(doc))
    return tmp_path


@pytest.mark.parametrize(
    "step, match",
    [
        ({"chosen": [0.9, 0.3]}, r"b\.json sequence 0 step 0 chosen \[0\.9, 0\.3\] lies off the map"),
        (
            {"stance": [[0.2, 0.3], [0.4, 0.3], [0.2, 0.15]]},
            r"b\.json sequence 0 step 0 stance must be four points",
        ),
        ({"foot": 4}, r"b\.json sequence 0 step 0 foot must be an index 0-3 into the stance, got 4"),
        ({"heading": "east"}, r"heading must be a finite number"),
        ({"stance": [[0.2, 0.3], [0.4, 0.3], [0.2, 0.15], [0.4]]}, r"stance\[3\] must be a point \[x, y\]"),
    ],
)
def test_bad_steps_name_file_sequence_step_and_key(tmp_path, step, match):
    with pytest.raises(ValueError, match=match):
        read_split(_write(tmp_path, step), "train", 0.01)


def test_bad_files_get_clear_errors(tmp_path):
    with pytest.raises(ValueError, match=r"b\.json cell_size 0\.02 differs from task\.cell_size 0\.01"):
        read_split(_write(tmp_path, cell_size=0.02), "train", 0.01)
    with pytest.raises(ValueError, match=r"b\.npy: heights hold NaN or inf"):
        read_split(_write(tmp_path, heights=np.full((50, 80), np.nan, np.float32)), "train", 0.01)
    with pytest.raises(
        FileNotFoundError, match=r"missing/train does not exist: a footstep data root holds train/"
    ):
        read_split(tmp_path / "missing", "train")
    (tmp_path / "train" / "b.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"b\.npy has no demonstrations file b\.json"):
        read_split(tmp_path, "train")


def test_a_chosen_foothold_outside_the_candidate_square_is_an_error(tmp_path):
    root = _write(tmp_path, {"chosen": [0.7, 0.3]})  # on the map, 0.5 m ahead of the swing foot
    (root / "val").mkdir()
    for f in (root / "train").iterdir():
        (root / "val" / f.name).write_bytes(f.read_bytes())
    task = FootstepTask(data={"root": str(root)})
    with pytest.raises(
        ValueError, match=r"train/b\.json sequence 0 step 0: the chosen foothold lies outside the 31 x 31"
    ):
        task.examples("train")
