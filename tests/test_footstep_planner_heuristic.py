"""Learning the footstep heuristic (thesis 6.6.2): body trajectories as 8-connected grid demonstrations, the
loss field, the least-squares scale, a tiny MmpBoost run through the Trainer, and the plan_footsteps CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import run_script

from learch_torch.planning.footstep import (
    Biped,
    Quadruped,
    body_cells,
    build_lattice,
    grid_heuristic,
    grid_shape,
    nearest_cells,
    plan_footsteps,
)
from learch_torch.tasks.footstep.terrain import TerrainConfig, generate_board
from learch_torch.tasks.footstep_heuristic import (
    CLEARANCE_NAMES,
    FEATURE_NAMES,
    NavigationHeuristic,
    Query,
    body_path,
    demonstrate,
    engineered_costs,
    feature_names,
    fit_scale,
    loss_field,
    map_features,
    train_heuristic,
)

SMALL = TerrainConfig(length=1.2, width=0.6, margin=0.3, section_length=(0.3, 0.5))


def small_demo(robot, seed: int):
    board = generate_board(np.random.default_rng(seed), SMALL)
    lat = build_lattice(robot, board.heights, board.cell_size, cell=0.05, headings=8)
    return demonstrate(board.heights, board.cell_size, lat, Query((0.15, 0.3, 0.0), (1.05, 0.3), 0.1))


@pytest.fixture(scope="module")
def demos():
    out, seed = [], 0
    while len(out) < 3:
        try:
            out.append(small_demo(Biped(), seed))
        except RuntimeError:  # unreachable goal on this board
            pass
        seed += 1
    return out


def test_body_path_is_an_8_connected_path_through_every_body_cell(demos):
    for d in demos:
        path = body_path(d.lattice, d.plan)
        steps = np.abs(np.diff(path, axis=0))
        assert steps.max() == 1 and (steps.sum(1) > 0).all(), "8-connected, no repeated cell"
        rc = np.clip(
            np.rint(d.plan.body[:, 1::-1] / d.lattice.cell).astype(int), 0, np.array(d.lattice.shape) - 1
        )
        assert {tuple(c) for c in rc} <= {tuple(c) for c in path}
        assert tuple(path[0]) == tuple(rc[0]) and tuple(path[-1]) == tuple(rc[-1])


def test_loss_field_is_zero_on_the_path_and_rises_with_distance():
    path = np.array([[2, c] for c in range(10)])
    loss = loss_field((8, 10), path, radius=2.0).reshape(8, 10)
    assert np.all(loss[2] == 0)
    np.testing.assert_allclose(loss[5, 4], 1 - np.exp(-9 / 8))
    assert np.all(np.diff(loss[2:, 5]) > 0)


def test_fit_scale_is_the_least_squares_ratio_of_remaining_cost_to_the_field(demos):
    rng = np.random.default_rng(0)
    fields = [rng.uniform(1, 5, d.lattice.shape) for d in demos]

    class Fixed(NavigationHeuristic):
        def field(self, heights, cell_size, lattice, goal):
            return fields[[d.lattice for d in demos].index(lattice)]

    num = den = 0.0
    for d, f in zip(demos, fields, strict=True):
        rc = np.clip(
            np.rint(d.plan.body[:, 1::-1] / d.lattice.cell).astype(int), 0, np.array(d.lattice.shape) - 1
        )
        g = f[rc[:, 0], rc[:, 1]]
        remaining = d.plan.cost - np.concatenate([[0.0], np.cumsum(d.plan.step_costs)])
        num, den = num + (remaining * g).sum(), den + (g * g).sum()
    assert fit_scale(Fixed(), demos) == pytest.approx(num / den, rel=1e-12)


def test_features_and_engineered_map_cover_the_lattice_grid(demos):
    d = demos[0]
    f = map_features(d.heights, d.cell_size, d.lattice.cell, d.lattice.shape)
    assert f.shape == (np.prod(d.lattice.shape), len(FEATURE_NAMES)) and np.isfinite(f).all()
    e = engineered_costs(d.heights, d.cell_size, d.lattice.cell, d.lattice.shape)
    assert e.shape == d.lattice.shape and (e >= 1).all()
    flat = map_features(np.zeros((40, 60)), 0.01, 0.05, (8, 12))
    np.testing.assert_allclose(flat, 0.0, atol=1e-12)  # every feature is relief, slope, roughness or range


def test_mmpboost_learns_a_heuristic_that_plans(demos, one_torch_thread):
    heuristic, summary = train_heuristic(demos[:2], demos[2:], stages=3, inner_iterations=3, threads=1)
    assert heuristic.scale > 0
    assert len(heuristic.model.terms) == 1 and len(heuristic.model.terms[0].fn.components) == 3
    assert summary["train_objective"][-1] <= summary["train_objective"][0]
    d = demos[2]
    h = heuristic(d.heights, d.cell_size, d.lattice, d.query.goal)
    assert h.shape == (d.lattice.num_states,) and np.isfinite(h).all() and (h >= 0).all()
    p = plan_footsteps(d.lattice, d.query.start, d.query.goal, radius=d.query.radius, heuristic=h)
    assert p.cost >= d.plan.cost - 1e-9


def test_plan_footsteps_cli_writes_the_plan_and_refuses_bad_starts_in_one_line(tmp_path):
    board = generate_board(np.random.default_rng(0), SMALL)
    np.save(tmp_path / "h.npy", board.heights)
    common = ["--heights", str(tmp_path / "h.npy"), "--goal", "1.05,0.3"]
    quadruped = [*common, "--robot", "quadruped", "--start", "0.15,0.3,0", "--out", str(tmp_path / "o")]
    run_script("plan_footsteps.py", *quadruped)
    out = json.loads((tmp_path / "o" / "plan.json").read_text())
    lat = build_lattice(Quadruped(), board.heights, 0.01)
    ref = plan_footsteps(lat, (0.15, 0.3, 0.0), (1.05, 0.3))
    assert out["cost"] == pytest.approx(ref.cost) and (tmp_path / "o" / "plan.png").stat().st_size > 1000
    again = run_script("plan_footsteps.py", *quadruped)  # the first plan is kept, the second goes beside it
    assert f"writing this one to {tmp_path / 'o'}-2" in again.stdout
    second = json.loads((tmp_path / "o-2" / "plan.json").read_text())
    assert (
        second["footholds"] == out["footholds"]
        and json.loads((tmp_path / "o" / "plan.json").read_text()) == out
    )
    bad = run_script(
        "plan_footsteps.py", *common, "--start", "0.0,0.3,0", "--out", str(tmp_path / "b"), check=False
    )
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and "error: the start right stance foot" in bad.stderr
    assert "infeasible: off the board" in bad.stderr
    wall = np.zeros((40, 100))
    wall[:, 40:70] = -0.3
    np.save(tmp_path / "w.npy", wall)
    far = run_script(
        "plan_footsteps.py",
        "--heights",
        str(tmp_path / "w.npy"),
        "--start",
        "0.2,0.2",
        "--goal",
        "0.9,0.2",
        "--out",
        str(tmp_path / "w"),
        check=False,
    )
    assert far.returncode == 2 and far.stderr.startswith(
        "error: no footstep sequence reaches the goal region"
    )


def test_a_coarser_2d_grid_reads_bilinearly_and_rasterises_the_body_path(demos, tmp_path, one_torch_thread):
    d = demos[0]
    lat, cell = d.lattice, 2 * d.lattice.cell
    ny, nx = grid_shape(lat, cell)
    assert (ny, nx) == ((lat.shape[0] - 1) // 2 + 1, (lat.shape[1] - 1) // 2 + 1)
    rows, cols = np.mgrid[0:ny, 0:nx]
    h = grid_heuristic(lat, 1.0 + rows + 3.0 * cols, 2.0, cell=cell)  # affine: bilinear reading is exact
    row = np.clip(lat.body[:, 1] / cell, 0, ny - 1)
    col = np.clip(lat.body[:, 0] / cell, 0, nx - 1)
    np.testing.assert_allclose(h, 2.0 * (1.0 + row + 3.0 * col), rtol=1e-12)
    with pytest.raises(ValueError, match=r"field must have the shape of its 0.1 m grid"):
        grid_heuristic(lat, np.ones(lat.shape), cell=cell)
    path = body_path(lat, d.plan, cell)
    steps = np.abs(np.diff(path, axis=0))
    assert steps.max() == 1 and (steps.sum(1) > 0).all()
    assert {tuple(c) for c in body_cells(lat, d.plan.states, cell)} <= {tuple(c) for c in path}
    heuristic, _ = train_heuristic(
        demos[:2], stages=2, inner_iterations=2, threads=1, grid_cell=cell, clearance=True
    )
    assert heuristic.cost_map(d.heights, d.cell_size, lat).shape == (ny, nx)
    heuristic.save(tmp_path / "h.pt")
    back = NavigationHeuristic.load(tmp_path / "h.pt")
    assert back.grid_cell == cell and back.clearance and back.scale == heuristic.scale
    np.testing.assert_allclose(
        back(d.heights, d.cell_size, lat, d.query.goal), heuristic(d.heights, d.cell_size, lat, d.query.goal)
    )


def test_clearance_features_are_distances_to_height_jumps():
    z = np.zeros((40, 100))
    z[:, 60:] = 0.08  # an 8 cm step at x = 0.6 m (1 cm cells)
    f = map_features(z, 0.01, 0.05, (8, 20), clearance=True)
    assert f.shape == (160, len(feature_names(True))) and feature_names(True)[-3:] == CLEARANCE_NAMES
    d3, d6, d12 = (f[:, len(FEATURE_NAMES) + k].reshape(8, 20) for k in range(3))
    x = np.arange(20) * 0.05
    # the 3-cell range window sees the step from columns 59 and 60 only: distances are to those columns
    np.testing.assert_allclose(d3, d6)
    expected = np.clip(np.abs(x - 0.595) - 0.005, 0, 0.4)
    np.testing.assert_allclose(d3, np.broadcast_to(expected, (8, 20)), atol=1e-6)
    np.testing.assert_allclose(d12, 0.4)  # no 12 cm jump anywhere


@pytest.mark.parametrize("cell", [None, 0.1])
def test_nearest_cells_is_the_nearest_cell_centre_by_brute_force(cell):
    board = generate_board(np.random.default_rng(0), SMALL)
    lat = build_lattice(Biped(), board.heights, board.cell_size)
    ny, nx = grid_shape(lat, cell)
    step = lat.cell if cell is None else cell
    rng = np.random.default_rng(1)
    xy = rng.uniform([-0.2, -0.2], [nx * step + 0.2, ny * step + 0.2], (200, 2))  # some off the grid
    got = nearest_cells(lat, xy, cell)
    rows = np.abs(xy[:, 1:2] - np.arange(ny)[None] * step).argmin(1)  # nearest row centre, off-grid clipped
    cols = np.abs(xy[:, 0:1] - np.arange(nx)[None] * step).argmin(1)
    np.testing.assert_array_equal(got, np.column_stack([rows, cols]))
    np.testing.assert_array_equal(body_cells(lat, None, cell), nearest_cells(lat, lat.body, cell))
