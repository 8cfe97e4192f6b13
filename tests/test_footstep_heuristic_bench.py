"""scripts/bench_footstep_heuristic.py end to end on a tiny setting of the walls family: training with stage
selection on validation boards, --fill, the table, summary and pictures."""

from __future__ import annotations

import json

from helpers import run_script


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
