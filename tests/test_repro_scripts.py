"""The reproduction scripts run from a fresh install, and each one's --quick mode reproduces the qualitative result
its full run reports (docs/learners.md), checked from its results.json with the tolerance stated, so a
regression in a learner fails here. The quick modes are seeded and single-threaded, hence deterministic."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_quick(script: str, out: Path) -> dict:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env={**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout}\n{proc.stderr}"
    table = (out / "table.md").read_text()
    assert table.count("|") > 10 and "python" in table
    assert (out / "plot.png").stat().st_size > 1000
    results = json.loads((out / "results.json").read_text())
    assert results
    return results


def first_within(trace: list[float], target: float) -> float:
    """First iteration whose objective is at most ``target`` (inf: never)."""
    return next((t for t, v in enumerate(trace) if v <= target), math.inf)


def check_loglinear_vs_linear_mmp(r: dict) -> None:
    """(a), Fig. 6.2 with full features: log-linear LEARCH goes below linear MMP's final training objective
    (subgradient method, 3x as many iterations) within its own iterations, and generalises better; tolerance:
    strict inequalities (no slack), since the quick run is deterministic."""
    full = r["full features (Fig. 6.2)"]
    below = full["claims"]["loglinear_below_linear_mmp_final"]
    runs = full["runs"]
    assert below is not None and below <= len(runs["log-linear LEARCH"]["objective"]) - 1
    ratio = full["claims"]["test_cost_ratio"]
    assert ratio["log-linear LEARCH"] < ratio["linear MMP (subgradient + Alg. 10)"]


def check_mmpboost(r: dict) -> None:
    """(b), Fig. 6.8: MmpBoost reaches a lower training objective than linear MMP at equal subgradient steps on
    both feature sets, and a lower held-out cost ratio with full features; strict inequalities."""
    for title in ("grayscale + 5 blurs + constant (Fig. 6.8)", "full features"):
        runs = r[title]
        lin = runs["linear MMP"]["train_objective"][-1]
        assert runs["MmpBoost (trees, 10 leaves)"]["train_objective"][-1] < lin, title
    full = r["full features"]
    assert (
        full["MmpBoost (trees, 10 leaves)"]["test"]["cost_ratio"] < full["linear MMP"]["test"]["cost_ratio"]
    )


def check_kernel_vs_euclidean(r: dict) -> None:
    """(c), Fig. 4.2: the projected Euclidean functional gradient reaches 0.1% of the best objective in fewer
    iterations than the RKHS gradient (which, in the quick run's 10 iterations, does not at all)."""
    keys = [k for k in r if k.endswith("RKHS (Alg. 7)")]
    assert keys
    for key in keys:
        euclid = r[key.replace("RKHS (Alg. 7)", "projected Euclidean (Alg. 8)")][
            "iterations_to_within_0.1pct"
        ]
        rkhs = r[key]["iterations_to_within_0.1pct"]
        assert euclid is not None and (rkhs is None or euclid < rkhs), key


def check_bundle_vs_fgd(r: dict) -> None:
    """(d), Table 4.1 optimisation: the bundle is within 1% of the best final objective in fewer iterations than
    any fixed step (tolerance: the 1% of the claim; the fixed steps may never get there)."""
    traces = r["traces"]
    best = min(t[-1] for t in traces.values())
    bundle = [k for k in traces if k.endswith(": bundle")]
    steps = [k for k in traces if ": step " in k]
    assert bundle and steps
    for key in bundle:
        pair = key.split(":")[0]
        mine = first_within(traces[key], 1.01 * best)
        assert mine < math.inf
        assert all(mine < first_within(traces[s], 1.01 * best) for s in steps if s.startswith(pair + ":"))


def check_learners_navigation(r: dict) -> None:
    """(e): log-linear LEARCH beats linear MMP on the same features (strictly); the exponentiated learners plan
    held-out paths at least 10% cheaper than uniform costs already in the quick run's 2 iterations (the additive
    and linear learners, with their small steps, need more and are not asserted here); the distilled network is
    within 0.1 of its teacher's cost ratio (the full run: +0.02)."""
    per = {name: runs[0] for name, runs in r["per_seed"].items()}
    uniform = per["uniform costs (straight line)"]["cost_ratio"]
    assert per["loglinear"]["cost_ratio"] < per["linear_mmp"]["cost_ratio"]
    for name in ("exp_learch (MLP ensemble)", "loglinear"):
        assert per[name]["cost_ratio"] < 0.9 * uniform, name
    teacher = per["exp_learch (MLP ensemble)"]["cost_ratio"]
    assert abs(per["exp_learch distilled (one network)"]["cost_ratio"] - teacher) <= 0.1


CHECKS = {
    "repro_loglinear_vs_linear_mmp.py": check_loglinear_vs_linear_mmp,
    "repro_mmpboost.py": check_mmpboost,
    "repro_kernel_vs_euclidean.py": check_kernel_vs_euclidean,
    "repro_bundle_vs_fgd.py": check_bundle_vs_fgd,
    "repro_learners_navigation.py": check_learners_navigation,
}


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(CHECKS))
def test_quick_reproduction_reproduces_its_result(script, tmp_path):
    CHECKS[script](run_quick(script, tmp_path))


def _sweep_module():
    from learch_torch.experiments import rare_terrain

    return rare_terrain


def test_sweep_selection_rules():
    """scripts/sweep_rare_terrain.py's selection rules (learch_torch.experiments.rare_terrain) against a hand-worked validation history: best.pt is the
    lowest objective, patience K stops after K validations without a lower one and keeps the best so far."""
    mod = _sweep_module()
    obj = [10.0, 6.0, 7.0, 5.0, 5.5, 5.2, 5.1, 4.0]  # iterations 0..7
    row = {
        "val_objective": obj,
        "val_cost_ratio": [3.0, 1.2, 1.1, 1.3, 1.3, 1.3, 1.3, 1.4],
        "curve": [{"val_plan_loss": v, "cost_ratio": 1.0} for v in (0.3, 0.2, 0.25, 0.1, 0.3, 0.3, 0.3)],
    }
    assert mod.select(row, "objective") == 7
    assert mod.select(row, "last") == 7
    assert mod.select(row, "val_ratio") == 2
    assert mod.select(row, "plan_loss") == 4  # curve rows are iterations 1..7
    assert mod.select(row, "patience3") == 3  # 4, 5, 6 do not beat 5.0: stop at 6, keep 3
    assert mod.select(row, "patience5") == 7
    assert mod.select(row, "patience1") == 1  # 7.0 > 6.0 at iteration 2
    with pytest.raises(ValueError, match="nope"):
        mod.select(row, "nope")


def test_sweep_plan_loss_scale_free():
    """The validation plan loss of the sweep is the loss field along the unaugmented plan per demonstrated cell:
    0 when the costs make the demonstration optimal, unchanged when all costs are scaled (unlike the objective)."""
    from learner_problems import noisy_grid_examples

    mod = _sweep_module()
    examples = noisy_grid_examples(n=3, size=10, seed=4)
    rng = np.random.default_rng(0)
    costs = [rng.uniform(0.5, 2.0, ex.num_elements) for ex in examples]
    base = mod.plan_loss(examples, costs)
    assert base > 0
    assert mod.plan_loss(examples, [7.0 * c for c in costs]) == pytest.approx(base, rel=1e-12)
    demo_cheap = []
    for ex in examples:
        c = np.full(ex.num_elements, 1e3)
        c[ex.demo.indices] = 1.0
        demo_cheap.append(c)
    assert mod.plan_loss(examples, demo_cheap) == pytest.approx(0.0, abs=1e-12)
