"""The pedestrian task: floor plans, discretised tracks, the folder format and its errors, jupedsim (optional
extra), the MaxEnt examples against soft_plan, metrics against hand-computed policies, and predict."""

from __future__ import annotations

import json
import sys

import cv2
import numpy as np
import pytest

from learch_torch.core.cost_function import CostFunction, Standardizer
from learch_torch.iohc.grid import action_index
from learch_torch.planning import plan_many, soft_cost_to_go, soft_plan
from learch_torch.tasks.pedestrian import PedestrianTask
from learch_torch.tasks.pedestrian.floorplan import generate_floorplan, largest_component
from learch_torch.tasks.pedestrian.folder import PedestrianRecord, read_split, write_split
from learch_torch.tasks.pedestrian.tracks import Track, check_track, discretize


def tiny_map():
    free = np.ones((12, 14), bool)
    free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = False
    free[3:9, 6] = False
    return free


def straight(r0, c0, r1, c1):
    n = max(abs(r1 - r0), abs(c1 - c0))
    return np.stack([np.round(np.linspace(r0, r1, n + 1)), np.round(np.linspace(c0, c1, n + 1))], 1).astype(
        int
    )


def poly(*points):
    """An 8-connected track through the given corners."""
    segs = [straight(*a, *b) for a, b in zip(points[:-1], points[1:], strict=True)]
    return np.concatenate([segs[0]] + [s[1:] for s in segs[1:]])


def tiny_root(tmp_path, n_train=3, n_val=2):
    free = tiny_map()  # the wall occupies rows 3-8 of column 6
    paths = [
        poly((2, 2), (2, 11), (10, 11)),
        poly((10, 2), (9, 3), (9, 7), (2, 12)),
        poly((5, 3), (9, 4), (9, 7), (10, 10)),
        poly((2, 12), (2, 6), (4, 4), (9, 4)),
    ]
    recs = lambda ps: [PedestrianRecord("office", free, 0.15, [Track(p, p[-1]) for p in ps])]  # noqa: E731
    write_split(tmp_path, "train", recs(paths[:n_train]))
    write_split(tmp_path, "val", recs(paths[-n_val:]))
    write_split(tmp_path, "test", recs(paths[-n_val:]))
    return tmp_path


def test_generated_floor_plans_are_connected_offices():
    for seed in range(3):
        plan = generate_floorplan(np.random.default_rng(seed))
        assert plan.shape == (60, 80)
        assert 0.6 < plan.free.mean() < 0.95
        assert (largest_component(plan.free) == plan.free).all()
        assert not plan.free[0].any() and not plan.free[:, 0].any()  # outer walls


def test_discretised_positions_are_8_connected_free_tracks():
    free = tiny_map()
    t = np.linspace(0, 1, 200)
    # metres: along row 2, brushing into the wall cell (3, 6) (y >= 0.45) as it passes, then down to row 10
    xy = np.concatenate([np.stack([0.3 + 1.5 * t, 0.44 + 0.02 * np.sin(20 * t)], 1), [[1.8, 1.55]]])
    track = discretize(xy, free, 0.15)
    assert track is not None
    assert track.cells[0].tolist() == [2, 2] and track.goal.tolist() == [10, 12]
    check_track(track.cells, track.goal, free, "t")
    assert free[track.cells[:, 0], track.cells[:, 1]].all()


@pytest.mark.parametrize(
    "cells,goal,match",
    [
        ([[2, 2], [2, 3], [2, 14]], [2, 14], r"track 0: goal \[2, 14\] is outside the 12x14 map"),
        ([[2, 2], [2, 3], [-1, 3]], [2, 3], r"track 0: cell 2 \[-1, 3\] leaves the 12x14 map"),
        ([[4, 5], [4, 6], [4, 7]], [4, 7], r"track 0: cell 1 \[4, 6\] enters an obstacle"),
        ([[2, 2], [2, 4], [2, 5]], [2, 5], r"cells 0 \[2, 2\] and 1 \[2, 4\] are not 8-connected"),
        ([[2, 2], [2, 3]], [5, 6], r"track 0: goal \[5, 6\] is in an obstacle"),
        ([[2, 2], [2, 3]], [2, 4], r"ends at \[2, 3\], not at its goal \[2, 4\]"),
    ],
)
def test_bad_tracks_in_the_folder_format_get_clear_errors(tmp_path, cells, goal, match):
    tiny_root(tmp_path)
    (tmp_path / "train" / "office.json").write_text(
        json.dumps({"cell_size": 0.15, "tracks": [{"goal": goal, "cells": cells}]})
    )
    with pytest.raises(ValueError, match=match):
        read_split(tmp_path, "train")


def test_folder_round_trip_and_missing_files(tmp_path):
    root = tiny_root(tmp_path)
    recs = read_split(root, "train")
    assert len(recs) == 1 and len(recs[0].tracks) == 3 and recs[0].cell_size == 0.15
    np.testing.assert_array_equal(recs[0].free, tiny_map())
    (root / "val" / "office.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"office.json is missing"):
        read_split(root, "val")
    cv2.imwrite(str(root / "test" / "office.png"), np.zeros((4, 4), np.uint16))
    with pytest.raises(ValueError, match=r"office.png has uint16 pixels; give an 8-bit occupancy PNG"):
        read_split(root, "test")


def test_simulating_without_jupedsim_names_the_extra(monkeypatch):
    from learch_torch.tasks.pedestrian.simulate import CrowdConfig, simulate_tracks

    monkeypatch.setitem(sys.modules, "jupedsim", None)
    plan = generate_floorplan(np.random.default_rng(0))
    with pytest.raises(ImportError, match=r"needs jupedsim.*pip install -e '\.\[pedestrian\]'"):
        simulate_tracks(plan, CrowdConfig(people=2), np.random.default_rng(0))


def test_jupedsim_walks_people_to_their_destinations():
    pytest.importorskip("jupedsim")
    from learch_torch.tasks.pedestrian.simulate import CrowdConfig, simulate_tracks

    plan = generate_floorplan(np.random.default_rng(3))
    tracks = simulate_tracks(
        plan, CrowdConfig(people=4, waypoints=(0, 0), max_seconds=120), np.random.default_rng(1)
    )
    assert len(tracks) >= 2
    for t in tracks:
        check_track(t.cells, t.goal, plan.free, "simulated")


def test_maxent_examples_are_the_tracks_nll_under_the_soft_planner(tmp_path):
    task = PedestrianTask(data={"root": str(tiny_root(tmp_path))}, temperature=0.3, samples=20, cut_every=3)
    ex = task.examples("train")
    assert len(ex) == 3 and len(ex.blocks) == 1  # tracks of one map share its block
    rng = np.random.default_rng(0)
    free = tiny_map()
    costs = [rng.uniform(1.0, 2.0, int(free.sum()))] * 3
    plans = plan_many([e.planner for e in ex], costs)
    for e, c, p in zip(ex, costs, plans, strict=True):
        grid = np.full(free.shape, np.inf)
        grid[free] = c
        cells = e.info["cells"]
        # the planner solves the floored costs c + floor T; its value is shifted by the demo's floor cost
        ref = soft_plan(grid + task.floor_cost, tuple(cells[0]), tuple(cells[-1]), temperature=0.3)
        assert task.floor_cost == pytest.approx(2.0 * 0.3)  # the default floor, 2 T
        shift = task.floor_cost * e.demo.weights.sum()
        assert p.value == pytest.approx(ref.soft_cost - shift, rel=1e-12)
        # T x NLL of the track under the floored model = demo cost - value = T x sum of -log pi over its steps
        policy = task.maxent_policy(grid, cells[-1])
        from learch_torch.iohc.grid import track_histories

        lp = policy.log_probs(track_histories(cells, 8))
        step_nll = -lp[np.arange(len(cells) - 1), action_index(np.diff(cells, axis=0))].sum()
        assert e.demo.dot(c) - p.value == pytest.approx(0.3 * step_nll, rel=1e-8)
    m = task.metrics(ex, costs, plans)
    assert set(m) == {"nll_per_step", "next_step_accuracy", "coverage"} and 0 <= m["coverage"] <= 1


def test_the_cost_floor_keeps_the_maxent_model_finite_for_any_costs(tmp_path):
    """With floor > floor_bound (1.7804: 4 e^-k + 4 e^(-sqrt2 k) = 1) every nonnegative cost vector, even ~0, has
    a finite soft value; without the floor the same costs diverge with the one-line error."""
    from learch_torch.planning.soft_elements import SoftPlanDivergedError, floor_bound

    k = floor_bound()
    assert 4 * np.exp(-k) + 4 * np.exp(-np.sqrt(2) * k) == pytest.approx(1.0, abs=1e-12)
    assert floor_bound(4) == pytest.approx(np.log(4))
    root = str(tiny_root(tmp_path))
    zero = [np.full(int(tiny_map().sum()), 1e-6)] * 3  # the soft planner takes costs > 0
    floored = PedestrianTask(data={"root": root}, temperature=0.5, floor=k + 0.05).examples("train")
    assert all(np.isfinite(p.value) for p in plan_many([e.planner for e in floored], zero))
    bare = PedestrianTask(data={"root": root}, temperature=0.5, floor=0).examples("train")
    with pytest.raises(SoftPlanDivergedError, match="too small for temperature T=0.5"):
        plan_many([e.planner for e in bare], zero)
    with pytest.raises(ValueError, match="task.floor must be >= 0"):
        PedestrianTask(data={"root": root}, floor=-1.0)
    with pytest.raises(ValueError, match="task.learner_defaults has unknown key 'steps'"):
        PedestrianTask(data={"root": root}, learner_defaults={"steps": 3})
    with pytest.raises(ValueError, match=r"task.learner_defaults.novelty must be a number >= 0, got -1"):
        PedestrianTask(data={"root": root}, learner_defaults={"novelty": -1})


def test_gibbs_models_are_fitted_by_the_task_not_by_a_learner(tmp_path):
    from learch_torch.core.task import FitRun, SelfFitting, fits_itself

    root = str(tiny_root(tmp_path))
    task = PedestrianTask(model="iohc", data={"root": root}, samples=5)
    assert isinstance(task, SelfFitting) and fits_itself(task)
    assert not fits_itself(PedestrianTask(data={"root": root}))
    with pytest.raises(ValueError, match=r"task.model=iohc .* fits itself .* no LEARCH examples"):
        task.examples("train")
    rows = [(r.t, r.row, r.model) for r in task.fit_steps(FitRun(3, 0, 1))]
    assert [t for t, _, _ in rows] == [0, 1, 2, 3]
    last = rows[-1][2]
    # the reported validation NLL is the NLL of Eq. 9.3 per step, recomputed independently here
    from learch_torch.iohc import per_step_nll

    val = task.grid_demos("val")
    for _, row, model in rows:
        assert row["val/objective"] == pytest.approx(per_step_nll(model, val), rel=1e-10)
        assert 0 <= row["val/next_step_accuracy"] <= 1
    restored = task.fitted_from_state(last.state_dict())
    assert np.array_equal(restored.w_c, last.w_c) and restored.kind == "iohc"
    with pytest.raises(
        ValueError, match="10 cost / 4 value entries; this task config has 10 cost features and 2 lags"
    ):
        PedestrianTask(model="iohc", data={"root": root}, lags=(1, 2)).fitted_from_state(last.state_dict())
    with pytest.raises(ValueError, match="task.model must be one of"):
        PedestrianTask(model="cnn")
    with pytest.raises(ValueError, match=r"task.fit has unknown keys \['lr'\]"):
        PedestrianTask(model="iohc", fit={"lr": 0.1})
    with pytest.raises(ValueError, match="task.fit.strategy=three_step fits the IOHC model"):
        PedestrianTask(model="gibbs", fit={"strategy": "three_step"})
    with pytest.raises(ValueError, match="task.fit.step must be > 0"):
        PedestrianTask(model="gibbs", fit={"step": 0})


def test_predict_answers_next_step_occupancy_and_futures(tmp_path):
    root = tiny_root(tmp_path)
    task = PedestrianTask(data={"root": str(root)}, samples=50, futures=3)
    model = CostFunction(Standardizer(len(task.feature_names)))  # all costs 1
    q = {
        "map": str(root / "train" / "office.png"),
        "observed": [[2, 2], [3, 3]],
        "goal": [10, 11],
        "horizon": 5,
    }
    pred = task.predict(model, q)
    probs = [s["probability"] for s in pred.answer["next_step"]]
    assert sum(probs) == pytest.approx(1.0)
    # oracle: the Gibbs policy of the soft cost-to-go at uniform costs 1 (T = 0.25), from cell (3, 3)
    free = tiny_map()
    grid = np.where(free, 1.0, np.inf)
    V = soft_cost_to_go(grid, (10, 11), temperature=0.25).value
    best = min(
        ((3 + dr, 3 + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr or dc) and free[3 + dr, 3 + dc]),
        key=lambda n: np.hypot(n[0] - 3, n[1] - 3) + V[n],
    )
    assert pred.answer["next_step"][0]["cell"] == list(best)
    assert np.asarray(pred.answer["occupancy"]).shape == (12, 14) and len(pred.answer["futures"]) == 3
    assert all(len(f) == 6 for f in pred.answer["futures"])
    assert pred.pictures["occupancy"].dtype == np.uint8
    with pytest.raises(ValueError, match=r"observed: cells 0 \[2, 2\] and 1 \[5, 5\] are not 8-connected"):
        task.predict(model, {**q, "observed": [[2, 2], [5, 5]]})
    with pytest.raises(ValueError, match=r"goal \[4, 6\] is outside the 12x14 map or in an obstacle"):
        task.predict(model, {**q, "goal": [4, 6]})
    with pytest.raises(ValueError, match="unknown query keys"):
        task.predict(model, {**q, "start": [1, 1]})


@pytest.mark.parametrize("strategy", ["joint", "three_step"])
def test_a_resumed_gibbs_fit_equals_the_uninterrupted_one(tmp_path, strategy):
    """Resuming after iteration 4 from the reported model and state (what last.pt keeps) gives the same
    iterates and rows, bit for bit, as 7 iterations without a stop (three-step: resumed inside stage 2)."""
    from learch_torch.core.task import FitResume, FitRun

    root = str(tiny_root(tmp_path))
    task = PedestrianTask(model="iohc", data={"root": root}, samples=5, fit={"strategy": strategy})
    full = [(r.t, r.row, r.model, r.state) for r in task.fit_steps(FitRun(7, 0, 1))]
    t, _, model, state = full[4]
    again = PedestrianTask(model="iohc", data={"root": root}, samples=5, fit={"strategy": strategy})
    resume = FitResume(t, again.fitted_from_state(model.state_dict()), state)
    rest = [(r.t, r.row, r.model, r.state) for r in again.fit_steps(FitRun(7, 0, 1, resume))]
    assert [r[0] for r in rest] == [5, 6, 7]
    drop = "time/"
    for a, b in zip(full[5:], rest, strict=True):
        assert {k: v for k, v in a[1].items() if not k.startswith(drop)} == {
            k: v for k, v in b[1].items() if not k.startswith(drop)
        }
        assert np.array_equal(a[2].w_c, b[2].w_c) and np.array_equal(a[2].w_v, b[2].w_v)
    if strategy == "three_step":
        assert state == {"stage": 2, "done": 2, "split": [2, 2, 3]}
        with pytest.raises(
            ValueError, match=r"trainer.iterations=9 splits the three-step strategy into \[3, 3, 3\]"
        ):
            list(again.fit_steps(FitRun(9, 0, 1, resume)))
