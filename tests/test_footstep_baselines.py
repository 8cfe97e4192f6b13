"""The footstep baselines (best fixed offset, nearest neighbour) against brute-force loops on tiny boards, the
per-decision metrics against the task's own means, the paired statistics by hand, and the study's --quick run."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from learch_torch.experiments.footstep_baselines import QUICK, decision_metrics, paired
from learch_torch.planning.elements import ArgminPlanner
from learch_torch.tasks.footstep import FootstepTask
from learch_torch.tasks.footstep.baselines import fixed_offset_index, nearest_neighbour_indices

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tiny():
    task = FootstepTask(data={"generated": {**QUICK, "seed": 3}})
    return task, task.examples("train"), task.examples("test")


def brute_fixed(train) -> int:
    """Argmin over candidates of the mean squared distance to the demonstrated candidate, by loops."""
    m = len(train[0].info["candidates"])
    best, best_k = np.inf, -1
    for k in range(m):
        total = 0.0
        for ex in train:
            c = ex.info["candidates"]
            total += float(((c[k] - c[ex.info["demo_index"]]) ** 2).sum())
        if total < best - 1e-12:
            best, best_k = total, k
    return best_k


def brute_nearest(train, test) -> list[int]:
    """Nearest training decision moving the same foot, by loops over pairs on standardised feature blocks."""
    rows = np.concatenate([ex.features.double().numpy() for ex in train])
    mean, std = rows.mean(0), rows.std(0)
    std[std <= 1e-12] = 1.0
    out = []
    for ex in test:
        a = (ex.features.double().numpy() - mean) / std
        best, pick = np.inf, -1
        for tr in train:
            if tr.info["foot"] != ex.info["foot"]:
                continue
            d = float((((tr.features.double().numpy() - mean) / std - a) ** 2).sum())
            if d < best:
                best, pick = d, tr.info["demo_index"]
        out.append(pick)
    return out


def test_fixed_offset_matches_brute_force(tiny):
    _, train, _ = tiny
    assert fixed_offset_index(train) == brute_fixed(train)


def test_nearest_neighbour_matches_brute_force(tiny):
    _, train, test = tiny
    want = brute_nearest(train, test)
    assert nearest_neighbour_indices(train, test, chunk=5).tolist() == want


def test_task_baselines_pick_the_rules(tiny):
    task, train, test = tiny
    rules = task.baselines(train, test)
    assert set(rules) == {"nominal", "fixed_offset", "nearest_neighbour"}
    assert {int(np.argmin(c)) for c in rules["fixed_offset"]} == {brute_fixed(train)}
    assert [int(np.argmin(c)) for c in rules["nearest_neighbour"]] == brute_nearest(train, test)
    assert {int(np.argmin(c)) for c in rules["nominal"]} == {task.robot.num_candidates // 2}
    assert set(task.baselines(train[:0], test)) == {"nominal"}


def test_decision_metrics_average_to_the_task_metrics(tiny):
    task, _, test = tiny
    rng = np.random.default_rng(0)
    picks = rng.integers(0, task.robot.num_candidates, len(test))
    costs = [np.where(np.arange(ex.num_elements) == k, 1.0, 2.0) for ex, k in zip(test, picks, strict=True)]
    want = task.metrics(list(test), costs, [ArgminPlanner(len(c)).plan(c) for c in costs])
    got = decision_metrics(list(test), picks, task.within)
    for key, v in want.items():
        assert got[key].mean() == pytest.approx(v, rel=1e-12)


def test_paired_statistics_by_hand():
    seeds = [
        {"learned": {"regret": np.array([1.0, 2.0])}, "b": {"regret": np.array([2.0, 4.0])}},
        {"learned": {"regret": np.array([0.0, 3.0])}, "b": {"regret": np.array([0.0, 1.0])}},
    ]
    p = paired(seeds, "b", "regret")
    d = np.array([-1.0, -2.0, 0.0, 2.0])
    se = np.sqrt(((d - d.mean()) ** 2).sum() / 3) / 2
    assert p["mean"] == pytest.approx(-0.25)
    assert p["se"] == pytest.approx(se)
    assert p["seed_mean"] == pytest.approx(-0.25) and p["seed_worst"] == pytest.approx(1.0)
    assert p["z"] == pytest.approx(0.25 / se)


def test_quick_run_writes_the_table(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "repro_footstep_baselines.py"),
            "--quick",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env={**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, proc.stderr
    table = (tmp_path / "table.md").read_text()
    assert "python" in table and "nearest_neighbour" in table and "paired SE" in table
    assert (tmp_path / "plot.png").stat().st_size > 1000
    r = json.loads((tmp_path / "results.json").read_text())
    assert set(r["means"]) == {"learned", "nominal", "fixed_offset", "nearest_neighbour"}
    assert r["seeds"] == [0] and r["iterations"] == 2
    shares = [w["share"] for w in r["where"].values()]
    assert len(shares) == 2 and sum(shares) == pytest.approx(1.0)
    for p in r["paired"].values():
        assert np.isfinite(p["mean"]) and p["se"] > 0
