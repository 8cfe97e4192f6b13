"""scripts/bench_footstep_heuristic.py (learch_torch.experiments.footstep_heuristic) end to end on a tiny setting of the walls family: training with stage
selection on validation boards, --fill, the table, summary and pictures; scale selection (--select-scale,
--block-infeasible select, validation rows completed), --best-first-map select, --jobs, --test-stream, the
trapped-board diagnostic (--examine) and --best-first-variant."""

from __future__ import annotations

import argparse
import json

import pytest
from helpers import run_script

from learch_torch.experiments import footstep_heuristic
from learch_torch.planning.footstep import Quadruped, build_lattice, plan_footsteps
from learch_torch.tasks.footstep_heuristic import NavigationHeuristic


def test_bench_runs_on_the_walls_family_with_stage_selection_and_fill(tmp_path):
    run_script(
        "bench_footstep_heuristic.py",
        *("--terrain", "walls", "--fill", "--robots", "quadruped", "--train", "2", "--val", "1"),
        *("--test", "2", "--select-stages", "1,2", "--cell", "0.05", "--headings", "8"),
        *("--no-diagnostic", "--out", str(tmp_path)),
        threads=1,
    )
    out = tmp_path / "walls"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["quadruped"]["boards"] == 2
    assert 0.0 <= summary["quadruped"]["line_blocked_fraction"] <= 1.0
    assert (
        "best-first/euclidean" in summary["quadruped"]
        and "weighted-1e6/euclidean" not in summary["quadruped"]
    )
    training = json.loads((out / "quadruped" / "training.json").read_text())
    assert training["stages"] in (1, 2) and set(training["stage_selection"]) == {"1", "2"}
    for name in ("plans.png", "speedup_histograms.png", "speedup_histograms_best_first.png"):
        assert (out / "quadruped" / name).stat().st_size > 0
    assert "| quadruped | best-first | euclidean |" in (out / "table.md").read_text()


@pytest.mark.parametrize("block_by", ["stance", "lattice"])
def test_bench_selects_the_scale_on_validation_boards_and_examines_boards(tmp_path, block_by):
    common = ("--terrain", "walls", "--fill", "--robots", "quadruped", "--train", "2", "--val", "1")
    common += ("--block-by", block_by)
    common += (
        "--stages",
        "2",
        "--cell",
        "0.05",
        "--headings",
        "8",
        "--no-diagnostic",
        "--out",
        str(tmp_path),
    )
    run_script(
        "bench_footstep_heuristic.py",
        *common,
        *("--test", "1", "--select-scale", "--scale-val", "2", "--scale-factors", "0.5,1"),
        *("--scale-quantiles", "0.9", "--block-infeasible", "select"),
        threads=1,
    )
    rdir = tmp_path / "walls" / "quadruped"
    sel = json.loads((rdir / "scale_selection.json").read_text())
    assert len(sel["validation_boards"]) == 2 and isinstance(sel["block_infeasible"], bool)
    for kind in ("learned", "engineered", "learned blocked", "engineered blocked"):
        assert set(sel[kind]["candidates"]) == {"lsq x0.5", "lsq x1", "quantile 0.9"}
        chosen = sel[kind]["candidates"][sel[kind]["chosen"]]
        within = [c for c in sel[kind]["candidates"].values() if c["excess_pct_mean"] <= 3.0]
        if within:  # the fastest candidate within the 3 % bound
            assert chosen["speedup_mean"] == max(c["speedup_mean"] for c in within)
    learned = NavigationHeuristic.load(rdir / "learned.pt")
    tag = "learned blocked" if sel["block_infeasible"] else "learned"
    assert learned.scale == sel[tag]["scale"] and learned.block_infeasible == sel["block_infeasible"]
    assert sel["block_by"] == block_by
    # the lattice-move maps' candidates are fitted on their own 2-D cost-to-go (the training lattices keep
    # their body moves); tests/test_footstep_heuristic_scale.py checks that fit against the full lattice
    if block_by == "lattice":
        assert (
            sel["learned blocked"]["candidates"]["lsq x1"]["scale"]
            != sel["learned"]["candidates"]["lsq x1"]["scale"]
        )
    run_script("bench_footstep_heuristic.py", *common, "--examine", "0", threads=1)
    (row,) = json.loads((rdir / "examine.json").read_text())
    assert row["board"] == 0 and row["learned"]["best_first_expanded"] > 0
    assert (rdir / "examine" / "board_0.png").stat().st_size > 0
    run_script("bench_footstep_heuristic.py", *common, "--best-first-variant", threads=1)
    bf = json.loads((rdir / f"best_first_{block_by}.json").read_text())
    (res,) = [json.loads(line) for line in (rdir / "results.jsonl").read_text().splitlines()]
    (var,) = [
        json.loads(line) for line in (rdir / f"results_best_first_{block_by}.jsonl").read_text().splitlines()
    ]
    euclid = res["plans"]["best-first/euclidean"]["expanded"]
    assert (
        bf["boards"] == 1
        and bf["learned"]["speedup_vs_euclidean_mean"] == euclid / var["learned"]["expanded"]
    )


def test_bench_completes_earlier_validation_rows_runs_boards_in_parallel_and_keeps_held_out_sets_apart(
    tmp_path,
):
    common = ("--terrain", "walls", "--fill", "--robots", "quadruped", "--train", "2", "--val", "1")
    common += ("--stages", "2", "--cell", "0.05", "--headings", "8", "--no-diagnostic", "--test", "2")
    common += ("--select-scale", "--scale-val", "2", "--scale-quantiles", "0.9", "--block-by", "lattice")
    common += ("--block-infeasible", "select")
    one, two = tmp_path / "one", tmp_path / "two"
    run_script(
        "bench_footstep_heuristic.py", *common, "--scale-factors", "0.5,1", "--out", str(one), threads=1
    )
    rdir = one / "walls" / "quadruped"

    def rows(path):
        return {r["board"]: r for r in map(json.loads, path.read_text().splitlines())}

    first = rows(rdir / "scale_validation.jsonl")
    # another candidate and the plain maps' candidates for the lattice-move maps: the earlier rows are completed
    # (one more line per board), their plans at unchanged scales kept, the blocked maps' re-planned
    (rdir / "scale_selection.json").unlink()
    again = ("--scale-factors", "0.5,0.8,1", "--lattice-scales", "plain", "--jobs", "2")
    run_script("bench_footstep_heuristic.py", *common, *again, "--out", str(one), threads=1)
    lines = (rdir / "scale_validation.jsonl").read_text().splitlines()
    second = rows(rdir / "scale_validation.jsonl")
    assert len(lines) == 2 * len(first) and set(second) == set(first)
    sel = json.loads((rdir / "scale_selection.json").read_text())
    plain, blocked = sel["learned"]["candidates"], sel["learned blocked"]["candidates"]
    assert {n: c["scale"] for n, c in plain.items()} == {n: c["scale"] for n, c in blocked.items()}
    for i, r in first.items():
        if "skipped" in r:
            continue
        for name in ("lsq x0.5", "lsq x1", "quantile 0.9", "best-first"):
            assert second[i]["learned"][name] == r["learned"][name]  # plain map, same scale: kept
        assert second[i]["learned blocked"]["lsq x1"]["scale"] == plain["lsq x1"]["scale"]
        assert r["learned blocked"]["lsq x1"]["scale"] != plain["lsq x1"]["scale"]
        assert "lsq x0.8" in second[i]["learned"] and "lsq x0.8" in second[i]["engineered blocked"]
    # the held-out boards in two processes give the rows of one (times aside)
    for name in ("learned.pt", "engineered.pt", "training.json", "scale_selection.json"):
        (two / "walls" / "quadruped").mkdir(parents=True, exist_ok=True)
        (two / "walls" / "quadruped" / name).write_bytes((rdir / name).read_bytes())
    (rdir / "results.jsonl").unlink()
    for out, jobs in ((one, "1"), (two, "2")):
        run_script(
            "bench_footstep_heuristic.py", *common, *again, "--jobs", jobs, "--out", str(out), threads=1
        )

    def untimed(row):
        return {k: untimed(v) for k, v in row.items() if "seconds" not in k} if isinstance(row, dict) else row

    got = [untimed(r) for r in rows(two / "walls" / "quadruped" / "results.jsonl").values()]
    assert got == [untimed(r) for r in rows(rdir / "results.jsonl").values()] and len(got) >= 2
    # another held-out set goes to another folder
    proc = run_script(
        "bench_footstep_heuristic.py", *common, "--test-stream", "4", "--out", str(one), check=False
    )
    assert proc.returncode != 0 and "holds held-out boards of --test-stream 3, not 4" in proc.stderr
    assert proc.stderr.count("\n") == 1
    proc = run_script(
        "bench_footstep_heuristic.py", *common, "--test-stream", "2", "--out", str(one), check=False
    )
    assert (
        proc.returncode == 2
        and "--test-stream 2 would reuse training (1) or validation (2) boards" in proc.stderr
    )


def _bench_module():
    return footstep_heuristic


def test_best_first_search_can_take_other_maps_than_the_scaled_settings(tmp_path):
    """--best-first-map select: best_first_maps reads the choice from scale_selection.json; a held-out board's
    best-first plans then come from those maps (against plans made here), the scaled settings' from the chosen
    ones; results of other best-first maps are refused."""
    bench = _bench_module()
    learned = NavigationHeuristic(None, scale=0.4)  # the engineered map stands in for a learned one
    engineered = NavigationHeuristic(None, scale=0.3)
    selection = {"block_infeasible": False, "block_by": "lattice", "block_core": 0}
    assert bench.best_first_maps(selection, learned, engineered) is None  # files written before the option
    assert (
        bench.best_first_maps({**selection, "best_first_block_infeasible": False}, learned, engineered)
        is None
    )
    bf = bench.best_first_maps({**selection, "best_first_block_infeasible": True}, learned, engineered)
    assert all(h.block_infeasible and h.block_by == "lattice" for h in bf) and bf[0].scale == 0.4
    args = argparse.Namespace(
        terrain="walls", seed=0, test_stream=3, cell=0.05, headings=8, grid_cell=None, no_diagnostic=True
    )
    robot = Quadruped()
    row = bench.evaluate_board(args, robot, 0, learned, engineered, best_first=bf)
    assert row["best_first_maps"] == "blocked by lattice" and row["moves_seconds"] >= 0
    board, q, _ = bench.board_and_query(args, "test", 0)
    lat = build_lattice(robot, board.heights, board.cell_size, cell=0.05, headings=8)
    for name, scaled, own in (("learned", learned, bf[0]), ("engineered", engineered, bf[1])):
        for setting, h in (("best-first", own), ("uninflated", scaled), ("inflated", scaled)):
            hv = h(board.heights, board.cell_size, lat, q.goal)
            p = plan_footsteps(
                lat, q.start, q.goal, radius=q.radius, heuristic=hv, weight=bench.SETTINGS[setting]
            )
            assert row["plans"][f"{setting}/{name}"]["expanded"] == p.expanded
        plain = scaled(board.heights, board.cell_size, lat, q.goal)
        p = plan_footsteps(
            lat, q.start, q.goal, radius=q.radius, heuristic=plain, weight=bench.SETTINGS["best-first"]
        )
        assert (
            row["plans"][f"best-first/{name}"]["expanded"] != p.expanded
        )  # the two maps are told apart here
    st = bench.statistics([row])
    assert st["best_first_maps"] == "blocked by lattice" and "heuristic_ms_mean/learned best-first" in st
    assert "best-first rows with the learned and engineered maps blocked by lattice" in bench.table({"q": st})
    res = tmp_path / "results.jsonl"
    res.write_text(json.dumps(row) + "\n")
    assert bench.held_out_rows(args, res, bf) == [row]
    with pytest.raises(
        SystemExit, match=r"holds best-first plans of other maps than this run's \(those of the scaled"
    ):
        bench.held_out_rows(args, res, None)
    proc = run_script(
        "bench_footstep_heuristic.py", "--best-first-map", "select", "--out", str(tmp_path), check=False
    )
    assert (
        proc.returncode == 2
        and "--best-first-map select chooses between the plain and blocked maps" in proc.stderr
    )
