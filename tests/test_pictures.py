"""Pictures a person reads without the docs: every task's picture of an example (``learch-evaluate
pictures=true``, TensorBoard, predictions) has a title strip, a legend whose first sample is the demonstration,
a colour bar whose ends are the colour map's ends, and a scale bar; the shared pieces against OpenCV's own
colour maps; the navigation folder reader's reports of paths given as [x, y] or as waypoints."""

import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from learch_torch.apps.pictures import pictures_dir, split_pictures, write_pictures
from learch_torch.tasks.common.render import (
    BACKGROUND,
    BAR_COLUMNS,
    MIN_WIDTH,
    RULE,
    SWATCH,
    ColourBar,
    Mark,
    Scale,
    bar_rows,
    colour_bar,
    frame,
    legend_row,
    scale_length,
)

sys.path.insert(0, str(Path(__file__).parent))


def cmap_end(level: int, cmap: int = cv2.COLORMAP_INFERNO) -> np.ndarray:
    """RGB of one level (0..255) of an OpenCV colour map: the oracle."""
    return cv2.applyColorMap(np.array([[level]], np.uint8), cmap)[0, 0, ::-1]


def test_colour_bar_runs_from_the_high_end_colour_at_the_top_to_the_low_end_at_the_bottom():
    for cmap in (cv2.COLORMAP_INFERNO, cv2.COLORMAP_JET):
        bar = ColourBar(np.log(2.0), np.log(50.0), "learned cost per cell (log scale)", cmap)
        strip = colour_bar(200, bar)
        top, last = bar_rows(200, bar)
        assert strip.shape[0] == 200 and last - top > 100
        column = strip[:, BAR_COLUMNS][:, 7]
        np.testing.assert_array_equal(column[top], cmap_end(255, cmap))
        np.testing.assert_array_equal(column[last], cmap_end(0, cmap))
    short = colour_bar(20, ColourBar(0.0, 1.0, "probability a cell is visited", log=False))
    assert short.shape[0] >= 60  # a body lower than the bar: the bar keeps its room


def test_scale_bars_are_1_2_or_5_units_and_at_most_120_pixels():
    assert scale_length(12.0) == 10  # 12 pixels per cell: 10 cells (120 px)
    assert scale_length(6 / 0.01) == 0.2  # footstep: 6 px per 1 cm cell -> 20 cm (120 px)
    assert scale_length(7.0) == 10 and scale_length(30.0) == 2 and scale_length(200.0) == 0.5


def legend_top(pic: np.ndarray) -> int:
    """The row of the rule between the picture and its legend (the last full-width row of the rule colour)."""
    rule = np.all(pic == np.asarray(RULE, np.uint8), axis=(1, 2))
    assert rule.any(), "no legend rule"
    return int(np.flatnonzero(rule)[-1])


def has(img: np.ndarray, colour) -> bool:
    return bool(np.any(np.all(img == np.asarray(colour, np.uint8), axis=-1)))


def check_framed(pic: np.ndarray, first: tuple[int, int, int], learned: tuple[int, int, int] | None) -> None:
    """Title strip written, legend below the rule: its first sample the demonstration's colour at its known
    place, the learned plan's colour somewhere in the legend."""
    assert pic.dtype == np.uint8 and pic.ndim == 3 and pic.shape[1] >= MIN_WIDTH
    assert (pic[:20].min(axis=-1) < 100).any(), "no title text"
    y0 = legend_top(pic)
    np.testing.assert_array_equal(pic[y0 + legend_row(0), 8 + SWATCH // 2], first)
    if learned is not None:
        assert has(pic[y0:], learned)


def test_frame_puts_title_bar_legend_and_scale_around_the_body():
    body = np.zeros((50, 300, 3), np.uint8)
    marks = [
        Mark("demonstration", (0, 225, 255)),
        Mark("learned plan", (255, 40, 220)),
        Mark("goal", (9, 9, 9), "dot"),
    ]
    pic = frame(body, "a title", marks, ColourBar(0.0, 1.0, "cost"), Scale(12.0))
    check_framed(pic, (0, 225, 255), (255, 40, 220))
    y0 = legend_top(pic)
    assert (pic[y0 + 1 :] != np.asarray(BACKGROUND, np.uint8)).any(
        axis=-1
    ).sum() > 200  # samples, text, scale bar


def written(task, examples, costs, tmp_path) -> list[np.ndarray]:
    """The PNGs write_pictures wrote of the examples' optimal plans under ``costs``, read back (RGB), checked
    against the task's own render."""
    plans = [e.planner.plan(c) for e, c in zip(examples, costs, strict=True)]
    files = write_pictures(task, examples, costs, plans, tmp_path / "pics")
    assert len(files) == len(examples) and all(f.stat().st_size > 0 for f in files)
    pics = [cv2.imread(str(f))[..., ::-1] for f in files]
    for ex, c, p, pic in zip(examples, costs, plans, pics, strict=True):
        assert pic.shape == task.render(ex, c, None, p).shape
    return pics


def test_navigation_pictures(tmp_path):
    from learch_torch.tasks.navigation import NavigationTask
    from learch_torch.tasks.navigation.render import DEMO, PLAN

    task = NavigationTask(data={"generated": {"num_train": 1, "num_val": 1, "num_test": 1, "size": 24}})
    ex = task.examples("val")
    for pic in written(task, ex, [np.linspace(1, 3, e.num_elements) for e in ex], tmp_path):
        check_framed(pic, DEMO, PLAN)


def test_footstep_pictures(tmp_path):
    from test_footstep_task import TINY

    from learch_torch.tasks.footstep import FootstepTask
    from learch_torch.tasks.footstep.render import GREEN, PURPLE, RED

    task = FootstepTask(data={"generated": TINY}, loss_scale=1.0)
    ex = task.examples("val")[:2]
    costs = [np.linspace(1, 2, e.num_elements) for e in ex]
    for pic in written(task, ex, costs, tmp_path):
        check_framed(pic, RED, GREEN)  # the stance first, then the footholds
        assert has(pic[legend_top(pic) :], PURPLE)


def test_pedestrian_pictures(tmp_path):
    from test_pedestrian import tiny_root

    from learch_torch.tasks.pedestrian import PedestrianTask
    from learch_torch.tasks.pedestrian.render import OBSERVED, PLAN

    task = PedestrianTask(data={"root": str(tiny_root(tmp_path))}, temperature=0.3)
    ex = task.examples("val")
    for pic in written(task, ex, [np.linspace(1, 3, e.num_elements) for e in ex], tmp_path):
        check_framed(pic, OBSERVED, PLAN)


def test_taxi_pictures(tmp_path):
    from learch_torch.tasks.taxi import TaxiTask
    from learch_torch.tasks.taxi.render import PATH, TRIP

    gen = {"seed": 1, "rows": 4, "cols": 4, "num_train": 2, "num_val": 2, "num_test": 2}
    task = TaxiTask(data={"generated": gen})
    ex = task.examples("val")
    costs = [10 * task.network.length * np.linspace(1, 2, task.network.num_edges) for _ in ex]
    for pic in written(task, ex, costs, tmp_path):
        check_framed(pic, TRIP, PATH)


@pytest.mark.slow
def test_grasp_pictures(tmp_path):
    from test_grasp_task import small_task

    from learch_torch.tasks.grasp.render import GREEN, RED

    task = small_task()
    ex = task.examples("val")
    costs = [np.linspace(1, 5, e.num_elements) for e in ex]
    for pic in written(task, ex, costs, tmp_path):
        check_framed(pic, RED, GREEN)


@pytest.mark.slow
def test_arm_pictures(tmp_path, one_torch_thread):
    from test_arm_task import GEN, TINY

    from learch_torch.tasks.arm import ArmTask

    task = ArmTask(data={"generated": GEN}, **TINY)
    ex = task.examples("val")[:1]
    costs = [e.info["context"].hidden for e in ex]
    for pic in written(task, ex, costs, tmp_path):
        check_framed(pic, (200, 40, 40), (40, 160, 40))


class Blind:
    """A task that cannot draw."""

    name = "blind"

    def render(self, example, costs, aug_plan, plan):
        raise NotImplementedError


def test_a_task_without_pictures_says_so_and_pictures_go_to_the_run_folder(tmp_path):
    line = split_pictures(Blind(), [object()], [np.ones(1)], [None], tmp_path / "p")
    assert line == "note: pictures=true: task 'blind' draws no pictures"
    run = tmp_path / "run"
    assert pictures_dir(run / "checkpoints" / "best.pt", "val") == (run / "pictures" / "val").resolve()
    assert pictures_dir(tmp_path / "model.pt", "test") == (tmp_path / "pictures" / "test").resolve()


# ------------------------------------------------------------------------------ demonstrations off the grid
def folder_with(tmp_path, path, size=(10, 30)):
    from learch_torch.tasks.navigation.folder import NavigationRecord, write_split

    image = np.zeros((*size, 3), np.uint8)
    write_split(tmp_path, "train", [NavigationRecord("map", image, [np.array([[0, 0], [1, 1]])])])
    (tmp_path / "train" / "map.json").write_text(json.dumps({"paths": [path]}))


def test_a_path_that_fits_only_as_x_y_is_told_to_swap(tmp_path):
    from learch_torch.tasks.navigation.folder import read_split

    folder_with(tmp_path, [[k, 0] for k in range(20)])  # 20 rows down a 10-row image: fits as [x, y] only
    with pytest.raises(
        ValueError, match=r"map\.json path 0: cell 10 \[10, 0\] lies outside .* fits only as \[x, y\]: swap"
    ):
        read_split(tmp_path, "train")
    folder_with(tmp_path, [[0, k] for k in range(40)])  # too long either way: no swap advice
    with pytest.raises(ValueError, match=r"cell 30 \[0, 30\] lies outside .* 0 <= col < 30$"):
        read_split(tmp_path, "train")


def test_a_path_of_waypoints_is_reported_as_such(tmp_path):
    from learch_torch.tasks.navigation.folder import read_split

    folder_with(tmp_path, [[0, 0], [3, 3], [6, 6], [7, 7]])
    with pytest.raises(
        ValueError,
        match=r"cells 0 \[0, 0\] and 1 \[3, 3\] are not neighbours.*2 of its 3 steps jump .* waypoints",
    ):
        read_split(tmp_path, "train")
    folder_with(tmp_path, [[0, 0], [1, 1], [2, 2], [5, 5]])
    with pytest.raises(
        ValueError, match=r"cells 2 \[2, 2\] and 3 \[5, 5\] .*\(1 of its 3 steps jump over cells\)"
    ):
        read_split(tmp_path, "train")
