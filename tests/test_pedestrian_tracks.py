"""``task.data.format=tracks``: pedestrian tracks in metres (``frame id x y`` text, jupedsim SQLite) over a ROS
map YAML become the task's cell tracks; bad inputs are one-line errors naming the file and line; the CLI trains
and predicts on them; the commands of docs/your_data.md run as written on the fixture they write."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import cv2
import docs_commands as dc
import numpy as np
import pytest
from helpers import run_script

from learch_torch.io.notes import DataNote
from learch_torch.tasks.pedestrian import PedestrianTask
from learch_torch.tasks.pedestrian.ros_map import read_ros_map
from learch_torch.tasks.pedestrian.track_files import read_samples
from learch_torch.tasks.pedestrian.track_fixture import write_fixture
from learch_torch.tasks.pedestrian.track_records import TrackSource, read_track_records

ROOT = Path(__file__).resolve().parents[1]
YAML = "image: m.png\nresolution: 0.5\norigin: [10.0, 20.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"


def tiny_map(folder: Path, yaml_text: str = YAML) -> Path:
    """A 4 x 5 map at 0.5 m per cell, lower-left corner at (10, 20) m; the cell of row 1, column 2 is a wall."""
    img = np.full((4, 5), 255, np.uint8)
    img[1, 2] = 0
    cv2.imwrite(str(folder / "m.png"), img)
    (folder / "m.yaml").write_text(yaml_text)
    return folder / "m.yaml"


def tracks_file(folder: Path, text: str) -> Path:
    (folder / "t.txt").write_text(text)
    return folder / "t.txt"


def read(folder: Path, text: str, yaml_text: str = YAML, fps: float | None = 10.0) -> dict:
    src = TrackSource(
        {"train": str(tracks_file(folder, text)), "val": str(folder / "t.txt")},
        str(tiny_map(folder, yaml_text)),
        fps,
    )
    return read_track_records(src)


def test_metres_to_cells_by_hand(tmp_path: Path) -> None:
    # by hand: column = floor((x - 10) / 0.5), row = 3 - floor((y - 20) / 0.5) (ROS rows count from the bottom)
    #   (10.25, 21.75) -> col 0, row 3 - 3 = 0;  (11.1, 21.6) -> col 2, row 0;  (12.4, 20.1) -> col 4, row 3
    #   person 2, comma separated, frames out of order: (12.2, 21.9) -> (0, 4) at frame 1, (11.3, 21.2) -> (1, 2)
    #   a wall, dropped; (10.7, 20.7) -> (2, 1) at frame 3
    text = "# frame id x y\n0 1 10.25 21.75\n1 1 11.1 21.6\n2 1 12.4 20.1\n3,2,10.7,20.7\n1,2,12.2,21.9\n2,2,11.3,21.2\n"
    with pytest.warns(DataNote, match=r"t\.txt: kept 2 of 2 tracks at 10 fps; dropped 1 points in obstacles"):
        rec = read(tmp_path, text)["train"][0]
    assert rec.cell_size == 0.5 and rec.free.shape == (4, 5) and not rec.free[1, 2] and rec.free.sum() == 19
    # the 8-connected fill between the samples: (0, 0) (0, 1) (0, 2), then diagonal-first to (3, 4)
    assert rec.tracks[0].cells.tolist() == [[0, 0], [0, 1], [0, 2], [1, 3], [2, 4], [3, 4]]
    assert rec.tracks[0].goal.tolist() == [3, 4]
    assert rec.tracks[1].cells.tolist() == [[0, 4], [1, 3], [2, 2], [2, 1]]


def test_world_to_cell_is_ros_convention(tmp_path: Path) -> None:
    m = read_ros_map(tiny_map(tmp_path))
    # cell centres: x = 10 + (c + 0.5) 0.5, y = 20 + (3 - r + 0.5) 0.5
    r, c = np.meshgrid(np.arange(4), np.arange(5), indexing="ij")
    centres = np.stack([10 + (c.ravel() + 0.5) * 0.5, 20 + (3 - r.ravel() + 0.5) * 0.5], axis=1)
    assert m.cells(centres).tolist() == np.stack([r.ravel(), c.ravel()], axis=1).tolist()


def test_negate_and_unknown_cells(tmp_path: Path) -> None:
    img = np.array([[0, 100, 255]], np.uint8)  # occupancy p = 1, 0.61, 0 (negate 0)
    cv2.imwrite(str(tmp_path / "m.png"), img)
    (tmp_path / "m.yaml").write_text(YAML)
    with pytest.warns(DataNote, match=r"1 unknown cells .* are obstacles"):
        assert read_ros_map(tmp_path / "m.yaml").free.tolist() == [[False, False, True]]
    (tmp_path / "m.yaml").write_text(YAML.replace("negate: 0", "negate: 1"))  # p = v / 255: 0, 0.39, 1
    with pytest.warns(DataNote):
        assert read_ros_map(tmp_path / "m.yaml").free.tolist() == [[True, False, False]]


def test_notes_say_what_was_dropped(tmp_path: Path) -> None:
    text = "0 1 10.25 21.75\n0 1 10.30 21.70\n1 1 10.75 21.75\n2 1 99 99\n0 2 10.25 20.25\n1 2 10.3 20.3\n"
    with pytest.warns(
        DataNote,
        match=r"kept 1 of 2 tracks at 10 fps; dropped 1 duplicate frames, 1 points off the map, 1 tracks shorter than 2 cells",
    ):
        rec = read(tmp_path, text)["train"][0]
    assert [t.cells.tolist() for t in rec.tracks] == [[[0, 0], [0, 1]]]


def test_goals_file_extends_tracks(tmp_path: Path) -> None:
    (tmp_path / "g.txt").write_text("2 10.75 20.25\n")  # person 2's goal: cell (3, 1), below their end (0, 1)
    src = TrackSource(
        str(
            tracks_file(
                tmp_path, "".join(f"{k} {k} 10.25 21.75\n{k + 1} {k} 10.75 21.75\n" for k in range(0, 6, 2))
            )
        ),
        str(tiny_map(tmp_path)),
        10.0,
        str(tmp_path / "g.txt"),
    )
    recs = read_track_records(src)
    # three people in one file: 60 % (2) train, 20 % (1) val, none left to test
    assert [len(recs[s][0].tracks) for s in ("train", "val")] == [2, 1] and "test" not in recs
    assert recs["train"][0].tracks[0].cells.tolist() == [[0, 0], [0, 1]]
    assert recs["train"][0].tracks[1].cells.tolist() == [[0, 0], [0, 1], [1, 1], [2, 1], [3, 1]]
    assert recs["train"][0].tracks[1].goal.tolist() == [3, 1]


@pytest.mark.parametrize(
    ("yaml_text", "match"),
    [
        (
            YAML.replace("resolution: 0.5\n", ""),
            r"m\.yaml: missing keys \['resolution'\]; a ROS map YAML has image, resolution",
        ),
        (
            YAML.replace("negate: 0\n", "").replace("free_thresh: 0.2\n", ""),
            r"missing keys \['negate', 'free_thresh'\]",
        ),
        (
            YAML.replace("resolution: 0.5", "resolution: 0"),
            r"m\.yaml: resolution must be a finite number of metres per cell > 0, got 0",
        ),
        (
            YAML.replace("resolution: 0.5", "resolution: .inf"),
            r"m\.yaml: resolution must be a finite number of metres per cell > 0, got inf",
        ),
        (YAML.replace("[10.0, 20.0, 0.0]", "[10.0, 20.0]"), r"m\.yaml: origin must be \[x, y, yaw\]"),
        (
            YAML.replace("[10.0, 20.0, 0.0]", "[10.0, 20.0, 0.3]"),
            r"m\.yaml: origin yaw 0\.3 is not supported; rotate the image",
        ),
        (YAML.replace("image: m.png", "image: gone.png"), r"m\.yaml: image .*gone\.png does not exist"),
        (
            YAML.replace("free_thresh: 0.2", "free_thresh: 0.9"),
            r"free_thresh 0\.9 must not exceed occupied_thresh 0\.65",
        ),
        ("resolution: [", r"m\.yaml: not valid YAML"),
    ],
)
def test_bad_map_yaml_is_refused(tmp_path: Path, yaml_text: str, match: str) -> None:
    with pytest.raises((ValueError, FileNotFoundError), match=match):
        read(tmp_path, "0 1 10.25 21.75\n1 1 10.75 21.75\n", yaml_text)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "0 1 10.25 21.75\n1 1 ten 21.75\n",
            r"t\.txt line 2: expected 4 numbers 'frame id x y' \(metres\), got '1 1 ten 21.75'",
        ),
        ("0 1 10.25 21.75\n\n1 1 10.75\n", r"t\.txt line 3: expected 4 numbers"),
        ("0 1 10.25 nan\n", r"t\.txt line 1: expected 4 numbers"),
        ("0 1.5 10.25 21.75\n", r"t\.txt line 1: the person id must be an integer"),
        ("# nothing\n", r"t\.txt: no 'frame id x y' lines"),
        # a track outside the map (positions in centimetres, or the wrong origin)
        (
            "0 1 10.25 21.75\n1 1 10.75 21.75\n0 2 1025 2175\n1 2 1075 2175\n",
            r"t\.txt line 3: person 2 lies entirely off the map \(x \[1025\.00, 1075\.00\] m.*the map covers x \[10\.00, 12\.50\] m, y \[20\.00, 22\.00\] m\); check the map's origin",
        ),
    ],
)
def test_bad_track_file_is_refused(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        read(tmp_path, text)


def test_bad_config_is_refused(tmp_path: Path) -> None:
    data = {
        "format": "tracks",
        "tracks": str(tracks_file(tmp_path, "0 1 10.25 21.75\n")),
        "map": str(tiny_map(tmp_path)),
    }
    with pytest.raises(
        ValueError, match=r"t\.txt is a text track file: give its frame rate, task\.data\.fps=FPS"
    ):
        PedestrianTask(data=data).records("train")
    with pytest.raises(
        ValueError, match=r"task\.data\.fps must be a finite number of frames per second > 0, got 0"
    ):
        PedestrianTask(data={**data, "fps": 0})
    with pytest.raises(ValueError, match=r"needs task\.data\.tracks=FILE and task\.data\.map=MAP\.yaml"):
        PedestrianTask(data={"format": "tracks", "map": data["map"]})
    with pytest.raises(
        ValueError, match=r"task\.data\.format must be one of \('folder', 'tracks'\), got 'csv'"
    ):
        PedestrianTask(data={"format": "csv"})
    with pytest.raises(ValueError, match=r"task\.data\.tracks has unknown keys \['training'\]"):
        PedestrianTask(data={**data, "tracks": {"training": "a"}})


def write_jupedsim_schema(path: Path, rows: list[tuple], fps: float = 5.0) -> None:
    """The tables jupedsim 1.x's SqliteTrajectoryWriter creates (its begin_writing), filled with ``rows``."""
    con = sqlite3.connect(path)
    con.execute(
        "CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL, pos_x REAL NOT NULL,"
        " pos_y REAL NOT NULL, ori_x REAL NOT NULL, ori_y REAL NOT NULL)"
    )
    con.execute("CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL)")
    con.executemany("INSERT INTO metadata VALUES(?, ?)", (("version", "2"), ("fps", str(fps))))
    con.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, 1.0, 0.0)", rows)
    con.commit()
    con.close()


def test_jupedsim_sqlite_schema(tmp_path: Path) -> None:
    db = tmp_path / "run.sqlite"
    write_jupedsim_schema(db, [(0, 7, 10.25, 21.75), (1, 7, 10.75, 21.75), (2, 7, 11.25, 21.25)])
    src = TrackSource({"train": str(db), "val": str(db)}, str(tiny_map(tmp_path)))
    with pytest.warns(
        DataNote, match=r"run\.sqlite: kept 1 of 1 tracks at 5 fps; dropped 1 points in obstacles"
    ):
        rec = read_track_records(src)["train"][0]
    # (11.25, 21.25) -> col 2, row 3 - 2 = 1: the wall, dropped, so the track ends at (0, 1)
    assert rec.tracks[0].cells.tolist() == [[0, 0], [0, 1]]
    with pytest.raises(
        ValueError, match=r"bad\.sqlite: not a jupedsim trajectory file .*needs tables trajectory_data"
    ):
        con = sqlite3.connect(tmp_path / "bad.sqlite")
        con.execute("CREATE TABLE other (a INTEGER)")
        con.commit()
        con.close()
        read_track_records(
            TrackSource({"train": str(tmp_path / "bad.sqlite"), "val": str(db)}, str(tiny_map(tmp_path)))
        )


def test_jupedsim_writer_output(tmp_path: Path) -> None:
    """A real jupedsim run written by its SqliteTrajectoryWriter reads back as tracks (jupedsim installed)."""
    jps = pytest.importorskip("jupedsim")
    from shapely import Polygon

    room = Polygon([(10.0, 20.0), (12.5, 20.0), (12.5, 22.0), (10.0, 22.0)])
    db = tmp_path / "jps.sqlite"
    writer = jps.SqliteTrajectoryWriter(output_file=db, every_nth_frame=10)
    sim = jps.Simulation(
        model=jps.CollisionFreeSpeedModel(), geometry=room, dt=0.01, trajectory_writer=writer
    )
    exit_id = sim.add_exit_stage(Polygon([(12.0, 20.2), (12.4, 20.2), (12.4, 20.6), (12.0, 20.6)]))
    journey = sim.add_journey(jps.JourneyDescription([exit_id]))
    for y in (21.7, 20.3):
        sim.add_agent(
            jps.CollisionFreeSpeedModelAgentParameters(
                journey_id=journey, stage_id=exit_id, position=(10.3, y), desired_speed=1.0, radius=0.15
            )
        )
    while sim.agent_count() and sim.iteration_count() < 2000:
        sim.iterate()
    writer.close()
    img = np.full((4, 5), 255, np.uint8)
    cv2.imwrite(str(tmp_path / "m.png"), img)
    (tmp_path / "m.yaml").write_text(YAML)
    recs = read_track_records(TrackSource({"train": str(db), "val": str(db)}, str(tmp_path / "m.yaml")))
    tracks = recs["train"][0].tracks
    # by hand: the starts (10.3, 21.7) -> (0, 0) and (10.3, 20.3) -> (3, 0); the last samples (every 0.1 s at
    # 1 m/s) lie within a cell of the exit's cells (2, 4) and (3, 4), where jupedsim removes the agents
    assert sorted(t.cells[0].tolist() for t in tracks) == [[0, 0], [3, 0]]
    assert all(t.cells[-1][0] >= 2 and t.cells[-1][1] >= 3 for t in tracks)
    assert read_samples(db, None).fps == 10.0


def test_train_and_predict_through_the_cli(tmp_path: Path) -> None:
    paths = write_fixture(tmp_path / "peds")
    data = [f"task.data.tracks={paths['tracks']}", f"task.data.map={paths['map']}", "task.data.fps=2.5"]
    run = tmp_path / "run"
    small = [
        "trainer.iterations=1",
        "trainer.progress=false",
        "task.samples=10",
        "regressor.members=2",
        "regressor.steps=10",
    ]
    train = run_script(
        "train.py", "task=pedestrian", "task.data.format=tracks", *data, *small, f"hydra.run.dir={run}"
    )
    assert (
        "note: " in train.stderr
        and "tracks.txt: kept 13 of 13 tracks at 2.5 fps; dropped 1 duplicate frames, 1 points in obstacles"
        in train.stderr
    )
    assert "train: 8 tracks" in train.stderr and "val: 3 tracks" in train.stderr
    query = ["observed=[[2,1],[2,2]]", "goal=[2,14]", "horizon=4", f"out_dir={tmp_path / 'pred'}"]
    run_script("predict.py", f"checkpoint={run}/checkpoints/best.pt", f"map={paths['map']}", *query)
    answer = json.loads((tmp_path / "pred" / "prediction.json").read_text())
    assert answer["next_step"][0]["cell"] == [2, 3] and len(answer["occupancy"]) == 14


def test_docs_page_commands_are_runnable() -> None:
    """docs/your_data.md writes its fixture, then trains and predicts on it (tests/test_docs_commands.py runs the
    page's commands as written, with its small settings; here: they are those commands and need no rule)."""
    cmds = dc.extract(ROOT / "docs" / "your_data.md")
    assert [c.tool for c in cmds][:4] == ["track_fixture", "train", "evaluate", "predict"]
    assert not any(c.long for c in cmds[:4])
    page = dc.prepare_page(cmds, Path("/tmp/unused"))
    assert [p.problems for p in page] == [[]] * len(page)
