"""``learch-train task=footstep_heuristic`` (regressed MMP, thesis 6.6.2 / 8.1) end to end: a tiny run from the
command line, its checkpoint used by ``learch-plan-footsteps --heuristic`` and the Python planner on a new board
(the oracle: the planner with the admissible Euclidean heuristic, and the exact cost-to-go from scipy's Dijkstra on
the reversed lattice), ``learch-evaluate``'s expansion ratios recomputed by hand, resume against an uninterrupted
run, the folder format, and the refusal of a heuristic file whose pickle would run code."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch
from helpers import run_script
from hydra import compose, initialize_config_dir
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from learch_torch.apps.train import train
from learch_torch.cli import CONFIG_DIR
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.io.notes import DataNote
from learch_torch.planning.footstep import (
    BEST_FIRST_WEIGHT,
    Biped,
    build_lattice,
    euclidean_heuristic,
    goal_region,
    plan_footsteps,
)
from learch_torch.tasks.footstep_heuristic import (
    FootstepHeuristicTask,
    NavigationHeuristic,
    train_heuristic,
)
from learch_torch.tasks.footstep_heuristic.boards import generated_board
from learch_torch.tasks.footstep_heuristic.folder import read_split

TINY = [
    "task=footstep_heuristic",
    "task.data.generated.num_train=2",
    "task.data.generated.num_val=1",
    "task.data.generated.num_test=1",
    "trainer.progress=false",
]
START, GOAL = (0.2, 0.75, 0.0), (2.8, 0.75)


def exact_cost_to_go(lat, goal, radius: float) -> np.ndarray:
    """(S,) the exact footstep cost-to-go of every state to the goal region (scipy Dijkstra, reversed graph)."""
    indptr, indices, weights = lat.csr(goal_region(lat, goal, radius))
    n = lat.num_states + 1
    graph = csr_matrix((weights + 1e-300, indices, indptr), shape=(n, n))
    return dijkstra(graph.T.tocsr(), indices=n - 1)[:-1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fh") / "run"
    run_script("train.py", *TINY, "trainer.iterations=2", f"hydra.run.dir={out}", threads=1)
    return out


@pytest.fixture(scope="module")
def new_board(tmp_path_factory):
    board, _, _ = generated_board("default", 0, 7, 0)  # a stream no split of the run draws from
    path = tmp_path_factory.mktemp("board") / "board.npy"
    np.save(path, board.heights)
    return path, board


def test_a_tiny_cli_run_writes_checkpoints_tensorboard_and_validation_ratios(run_dir):
    best = load_checkpoint(run_dir / "checkpoints" / "best.pt")
    last = load_checkpoint(run_dir / "checkpoints" / "last.pt")
    assert last["iteration"] == 2 and best["family"] == "task" and best["fitted_by"] == "task"
    rows = last["history"]
    assert [r["iteration"] for r in rows] == [0, 1, 2]
    for r in rows:
        assert r["val/uninflated/expansion_ratio_worst"] <= r["val/uninflated/expansion_ratio_mean"]
        assert r["val/uninflated/cost_excess_pct_worst"] >= r["val/uninflated/cost_excess_pct_mean"] >= -1e-9
    monitor = [r["val/uninflated/expansion_ratio_mean"] for r in rows]
    assert best["best"]["val/uninflated/expansion_ratio_mean"] == max(monitor)  # mode max, the task's default
    assert any(p.name.startswith("events.out.tfevents") for p in (run_dir / "tb").rglob("*"))


def test_plans_with_the_checkpoint_are_within_the_inadmissibility_bound_of_the_optimum(
    run_dir, new_board, tmp_path
):
    path, board = new_board
    best = run_dir / "checkpoints" / "best.pt"
    args = ["--heights", str(path), "--start", "0.2,0.75,0", "--goal", "2.8,0.75"]
    run_script("plan_footsteps.py", *args, "--heuristic", str(best), "--out", str(tmp_path / "l"))
    learned = json.loads((tmp_path / "l" / "plan.json").read_text())
    lat = build_lattice(Biped(), board.heights, board.cell_size)
    optimal = plan_footsteps(lat, START, GOAL, heuristic=euclidean_heuristic(lat, GOAL, 0.15))
    exact = exact_cost_to_go(lat, GOAL, 0.15)
    assert optimal.cost == pytest.approx(exact[optimal.states[0]], rel=1e-9)  # the oracle agrees with itself
    # the Python planner with the same file gives the CLI's plan
    nav = NavigationHeuristic.load(best)
    h = nav(board.heights, board.cell_size, lat, GOAL)
    again = plan_footsteps(lat, START, GOAL, heuristic=h)
    assert (again.cost, again.expanded) == (pytest.approx(learned["cost"]), learned["expanded"])
    # A* (which reopens states) with h <= h* + delta returns a cost within delta of the optimum
    region, finite = goal_region(lat, GOAL, 0.15), np.isfinite(exact)
    delta = max(0.0, float((h - exact)[finite & ~region].max()))
    assert optimal.cost - 1e-9 <= learned["cost"] <= optimal.cost + delta + 1e-6
    # scaled down to be admissible on this board (h <= h*), the learned heuristic's plan is optimal
    unit = h / nav.scale
    ok = finite & ~region & (unit > 0)
    admissible = float((exact[ok] / unit[ok]).min())
    run_script(
        "plan_footsteps.py",
        *args,
        *("--heuristic", "learned", "--model", str(best), "--scale", repr(admissible)),
        *("--out", str(tmp_path / "a")),
    )
    plan = json.loads((tmp_path / "a" / "plan.json").read_text())
    assert plan["cost"] == pytest.approx(optimal.cost, rel=1e-9)


def test_learch_predict_answers_a_query_with_the_python_planners_plan(run_dir, new_board, tmp_path):
    path, board = new_board
    best = run_dir / "checkpoints" / "best.pt"
    query = ("heights=" + str(path), "start=[0.2,0.75,0.0]", "goal=[2.8,0.75]", "weight=best-first")
    run_script("predict.py", f"checkpoint={best}", *query, f"out_dir={tmp_path / 'p'}")
    answer = json.loads((tmp_path / "p" / "prediction.json").read_text())
    lat = build_lattice(Biped(), board.heights, board.cell_size)
    h = NavigationHeuristic.load(best)(board.heights, board.cell_size, lat, GOAL)
    plan = plan_footsteps(lat, START, GOAL, heuristic=h, weight=BEST_FIRST_WEIGHT)
    assert (answer["cost"], answer["expanded"]) == (pytest.approx(plan.cost), plan.expanded)
    assert answer["body"] == plan.body.round(4).tolist()


def test_evaluate_reports_the_ratios_and_excesses_that_planning_by_hand_gives(run_dir):
    proc = run_script("evaluate.py", f"checkpoint={run_dir / 'checkpoints' / 'best.pt'}", "split=test")
    got = json.loads(proc.stdout)
    task = FootstepHeuristicTask(data={"generated": {"num_train": 2, "num_val": 1, "num_test": 1}})
    (d,) = task.demonstrations("test")
    nav = NavigationHeuristic.load(run_dir / "checkpoints" / "best.pt")
    h = nav(d.heights, d.cell_size, d.lattice, d.query.goal)
    q, he = d.query, euclidean_heuristic(d.lattice, d.query.goal, d.query.radius)
    optimal = plan_footsteps(d.lattice, q.start, q.goal, radius=q.radius, heuristic=he)
    for name, w in (("uninflated", 1.0), ("best_first", BEST_FIRST_WEIGHT)):
        p = plan_footsteps(d.lattice, q.start, q.goal, radius=q.radius, heuristic=h, weight=w)
        e = plan_footsteps(d.lattice, q.start, q.goal, radius=q.radius, heuristic=he, weight=w)
        for stat in ("mean", "median", "worst"):
            assert got[f"{name}/expansion_ratio_{stat}"] == pytest.approx(e.expanded / p.expanded)
        excess = 100 * (p.cost - optimal.cost) / optimal.cost
        assert got[f"{name}/cost_excess_pct_mean"] == pytest.approx(excess)
        assert got[f"{name}/cost_excess_pct_worst"] == pytest.approx(excess)
    assert (
        got["queries"] == 1
        and got["iteration"] == load_checkpoint(run_dir / "checkpoints" / "best.pt")["iteration"]
    )


def _cfg(run: str, overrides: list[str]):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(
            "train",
            overrides=[*TINY, *overrides, f"trainer.checkpoint_dir={run}/checkpoints", "logger=none"],
        )


def test_a_resumed_fit_equals_the_uninterrupted_one_and_the_benchmarks_training(tmp_path):
    whole = train(_cfg(str(tmp_path / "a"), ["trainer.iterations=4"]), run_dir=tmp_path / "a")
    train(_cfg(str(tmp_path / "b"), ["trainer.iterations=2"]), run_dir=tmp_path / "b")
    train(_cfg(str(tmp_path / "b"), ["trainer.iterations=4", "trainer.resume=true"]), run_dir=tmp_path / "b")
    a = load_checkpoint(tmp_path / "a" / "checkpoints" / "last.pt")
    b = load_checkpoint(tmp_path / "b" / "checkpoints" / "last.pt")
    assert whole["iterations"] == 4 and b["iteration"] == 4
    assert len(a["history"]) == len(b["history"]) == 5
    for ra, rb in zip(a["history"], b["history"], strict=True):
        keys = {k for k in ra if not k.startswith("time/")}
        assert keys == {k for k in rb if not k.startswith("time/")}
        for k in keys:
            assert rb[k] == pytest.approx(ra[k], rel=1e-6, abs=1e-9), k
    ha, hb = NavigationHeuristic.from_state_dict(a["model"]), NavigationHeuristic.from_state_dict(b["model"])
    task = FootstepHeuristicTask(data={"generated": {"num_train": 2, "num_val": 1, "num_test": 1}})
    d = task.demonstrations("val")[0]
    np.testing.assert_allclose(
        hb(d.heights, d.cell_size, d.lattice, d.query.goal),
        ha(d.heights, d.cell_size, d.lattice, d.query.goal),
    )
    # the same regressed MMP as the benchmark's train_heuristic on the same boards
    bench, _ = train_heuristic(task.demonstrations("train"), stages=4, seed=0, threads=1)
    assert ha.scale == pytest.approx(bench.scale, rel=1e-6)
    np.testing.assert_allclose(
        ha.cost_map(d.heights, d.cell_size, d.lattice),
        bench.cost_map(d.heights, d.cell_size, d.lattice),
        rtol=1e-5,
    )


def test_a_data_folder_of_boards_and_queries_trains_as_the_generated_boards_do(tmp_path):
    gen = FootstepHeuristicTask(data={"generated": {"num_train": 2, "num_val": 1, "num_test": 0}})
    for split in ("train", "val"):
        gen.data_format.write_split(tmp_path / "data", split, gen.records(split))
    boards = read_split(tmp_path / "data", "train")
    assert [b.name for b in boards] == ["train_000", "train_001"] and len(boards[0].queries) == 1
    folder = FootstepHeuristicTask(data={"root": str(tmp_path / "data")})
    assert "2 biped queries" in folder.describe("train")
    for a, b in zip(gen.demonstrations("train"), folder.demonstrations("train"), strict=True):
        assert a.plan.cost == pytest.approx(b.plan.cost) and np.array_equal(a.plan.states, b.plan.states)
    doc = json.loads((tmp_path / "data" / "train" / "train_000.json").read_text())
    doc["queries"][0]["goal"] = [9.0, 0.5]
    (tmp_path / "data" / "train" / "train_000.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"train_000\.json query 0 goal \(9, 0\.5\) lies off the map"):
        FootstepHeuristicTask(data={"root": str(tmp_path / "data")}).demonstrations("train")
    doc["queries"][0]["goal"] = [2.8, 0.75]
    doc["queries"][0]["start"] = [0.0, 0.75, 0.0]  # the biped's feet would stand off the board
    (tmp_path / "data" / "train" / "train_000.json").write_text(json.dumps(doc))
    skipping = FootstepHeuristicTask(data={"root": str(tmp_path / "data")})
    with pytest.warns(
        DataNote, match=r"train_000\.json query 0 skipped for the biped: the start .* infeasible"
    ):
        assert len(skipping.demonstrations("train")) == 1
    assert skipping.describe("train").endswith("1 skipped)")
    doc["queries"][0]["start"] = [2.7, 0.75, 0.0]  # within the goal radius: nothing to plan
    (tmp_path / "data" / "train" / "train_000.json").write_text(json.dumps(doc))
    with pytest.raises(
        ValueError, match=r"train_000\.json query 0 start \(2\.7, 0\.75\) lies within the goal radius"
    ):
        FootstepHeuristicTask(data={"root": str(tmp_path / "data")}).demonstrations("train")
    with pytest.raises(
        ValueError, match=r"split=train: the training queries keep their lattices' states only"
    ):
        skipping.evaluate_fitted(None, "train")  # type: ignore[arg-type]


def test_a_footstep_task_folder_reads_one_query_per_walk():
    boards = read_split("data/footstep_example", "train")
    walks = json.loads(open(f"data/footstep_example/train/{boards[0].name}.json").read())["sequences"]
    assert len(boards[0].queries) == len(walks)
    first = walks[0][0]
    q = boards[0].queries[0]
    np.testing.assert_allclose(q.start[:2], np.mean(first["stance"], axis=0))
    assert q.start[2] == pytest.approx(first["heading"]) and q.radius == 0.15


class _Payload:
    """Unpickling this runs ``os.system``: what a malicious shared heuristic file could hold."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_heuristic_file_whose_pickle_runs_code_is_refused_in_one_line(tmp_path, new_board):
    marker = tmp_path / "ran"
    evil = tmp_path / "shared.pt"
    torch.save({"model": None, "scale": _Payload(str(marker))}, evil)
    with pytest.raises(ValueError, match=r"^heuristic file .*shared\.pt refused: it holds Python objects"):
        NavigationHeuristic.load(evil)
    path, _ = new_board
    proc = run_script(
        "plan_footsteps.py",
        *("--heights", str(path), "--start", "0.2,0.75,0", "--goal", "2.8,0.75", "--heuristic", str(evil)),
        *("--out", str(tmp_path / "o")),
        check=False,
    )
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0
    assert proc.stderr.startswith("error: heuristic file") and "refused" in proc.stderr
    assert not marker.exists() and not (tmp_path / "o").exists()
    with pytest.raises(ValueError, match=r"is corrupt or not a torch file"):
        (tmp_path / "junk.pt").write_bytes(b"not a zip")
        NavigationHeuristic.load(tmp_path / "junk.pt")


# ---------------------------------------------------------------- task.method=mmsr | mmsr_value (thesis 8)


def test_a_tiny_mmsr_cli_run_trains_checkpoints_and_plans_with_its_heuristic(tmp_path, new_board):
    run = tmp_path / "mmsr"
    run_script(
        "train.py", *TINY, "task.method=mmsr", "trainer.iterations=2", f"hydra.run.dir={run}", threads=1
    )
    best, last = (load_checkpoint(run / "checkpoints" / f"{n}.pt") for n in ("best", "last"))
    assert last["iteration"] == 2 and best["fitted_by"] == "task"
    rows = last["history"]
    assert [r["iteration"] for r in rows] == [0, 1, 2]
    assert all(r["val/rms_error"] >= 0 and r["val/objective"] >= 0 for r in rows)
    assert all(r["train/objective"] >= 0 for r in rows[1:])
    monitor = [r["val/uninflated/expansion_ratio_mean"] for r in rows]
    assert best["best"]["val/uninflated/expansion_ratio_mean"] == max(monitor)
    nav = NavigationHeuristic.load(run / "checkpoints" / "best.pt")
    assert nav.scale == 1.0 and nav.value_weights == ()  # MMSR's costs are in footstep-cost units
    path, board = new_board
    args = ["--heights", str(path), "--start", "0.2,0.75,0", "--goal", "2.8,0.75"]
    run_script(
        "plan_footsteps.py",
        *args,
        "--heuristic",
        str(run / "checkpoints" / "best.pt"),
        "--out",
        str(tmp_path / "p"),
    )
    got = json.loads((tmp_path / "p" / "plan.json").read_text())
    lat = build_lattice(Biped(), board.heights, board.cell_size)
    plan = plan_footsteps(lat, START, GOAL, heuristic=nav(board.heights, board.cell_size, lat, GOAL))
    assert (got["cost"], got["expanded"]) == (pytest.approx(plan.cost), plan.expanded)


def test_a_resumed_mmsr_value_fit_equals_the_uninterrupted_one(tmp_path, new_board):
    over = ["task.method=mmsr_value"]
    train(_cfg(str(tmp_path / "a"), [*over, "trainer.iterations=3"]), run_dir=tmp_path / "a")
    train(_cfg(str(tmp_path / "b"), [*over, "trainer.iterations=1"]), run_dir=tmp_path / "b")
    train(
        _cfg(str(tmp_path / "b"), [*over, "trainer.iterations=3", "trainer.resume=true"]),
        run_dir=tmp_path / "b",
    )
    a = load_checkpoint(tmp_path / "a" / "checkpoints" / "last.pt")
    b = load_checkpoint(tmp_path / "b" / "checkpoints" / "last.pt")
    for ra, rb in zip(a["history"], b["history"], strict=True):
        for k in (k for k in ra if not k.startswith("time/")):
            assert rb[k] == pytest.approx(ra[k], rel=1e-6, abs=1e-9), k
    ha, hb = NavigationHeuristic.from_state_dict(a["model"]), NavigationHeuristic.from_state_dict(b["model"])
    assert len(ha.value_weights) == 2 and ha.value_weights == pytest.approx(hb.value_weights)
    _, board = new_board
    lat = build_lattice(Biped(), board.heights, board.cell_size)
    h = ha(board.heights, board.cell_size, lat, GOAL)
    np.testing.assert_allclose(hb(board.heights, board.cell_size, lat, GOAL), h)
    assert h.min() >= 0  # the value approximator is clipped at 0
    with pytest.raises(ValueError, match=r"task\.method must be one of"):
        FootstepHeuristicTask(method="mmsc")
