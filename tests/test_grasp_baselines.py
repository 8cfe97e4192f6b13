"""The grasp baselines against independent oracles: nearest neighbour against a loop over the training examples,
the regressor against ridge regression solved in closed form with its penalty chosen by explicit leave-one-out,
the answers' cells against a loop over the grid; learch-evaluate reports them; the study's --quick run writes its
table."""

import numpy as np
import pytest
import torch
from test_repro_scripts import run_quick

from learch_torch.core.example import Example
from learch_torch.experiments.common_baselines import train_run
from learch_torch.experiments.grasp_baselines import QUICK, per_example
from learch_torch.planning.elements import ArgminPlanner, Visitation
from learch_torch.tasks.grasp.baselines import (
    RIDGE_ALPHAS,
    baseline_costs,
    descriptors,
    encode,
    nearest_training,
    regressor_predictions,
)
from learch_torch.tasks.grasp.controller import PreshapeGrid

GRID = PreshapeGrid(rolls=4, spreads=3, standoffs=2)


def examples(rng, n, m=GRID.size, d=3):
    out = []
    for _ in range(n):
        f = torch.from_numpy(rng.normal(size=(m, d)) * [1.0, 10.0, 0.1] + [0.0, 5.0, 0.0]).float()
        cell = int(rng.integers(m))
        out.append(Example(f, Visitation(np.array([cell]), np.array([1.0])), np.zeros(m), ArgminPlanner(m)))
    return out


def test_descriptors_and_nearest_neighbour_by_loops():
    rng = np.random.default_rng(0)
    train, test = examples(rng, 7), examples(rng, 4)
    tx, x = descriptors(train, test)
    cells = np.concatenate([ex.features.double().numpy() for ex in train])  # (7 M, d)
    mean, std = cells.mean(0), cells.std(0, ddof=1)
    for ex, row in zip(test, x, strict=True):
        assert row == pytest.approx(((ex.features.double().numpy() - mean) / std).ravel(), abs=1e-9)
    for i in range(len(test)):
        dist = [np.linalg.norm(x[i] - tx[j]) for j in range(len(train))]
        assert nearest_training(tx, x[i : i + 1])[0] == int(np.argmin(dist))
    costs = baseline_costs(GRID, train, test)["nearest_neighbour"]
    for i, c in enumerate(costs):
        j = int(np.argmin([np.linalg.norm(x[i] - tx[k]) for k in range(len(train))]))
        assert int(np.argmin(c)) == int(train[j].demo.indices[0])


def ridge(X, Z, alpha):
    """Ridge with an intercept in closed form: (w, b)."""
    mx, mz = X.mean(0), Z.mean(0)
    Xc = X - mx
    w = np.linalg.solve(Xc.T @ Xc + alpha * np.eye(X.shape[1]), Xc.T @ (Z - mz))
    return w, mz - mx @ w


def test_regressor_against_closed_form_ridge_and_explicit_leave_one_out():
    rng = np.random.default_rng(1)
    n, D = 12, 5
    X = rng.normal(size=(n, D))
    cells = rng.integers(GRID.size, size=n)
    Z = encode(GRID, GRID.values()[cells])
    Xq = rng.normal(size=(3, D))

    def loo(alpha):
        err = 0.0
        for i in range(n):
            keep = np.arange(n) != i
            w, b = ridge(X[keep], Z[keep], alpha)
            err += float(((X[i] @ w + b - Z[i]) ** 2).mean())
        return err

    best = min(RIDGE_ALPHAS, key=loo)
    w, b = ridge(X, Z, best)
    assert regressor_predictions(GRID, X, cells, Xq) == pytest.approx(Xq @ w + b, abs=1e-8)


def test_regressor_answers_the_nearest_cell_of_its_prediction():
    rng = np.random.default_rng(2)
    train, test = examples(rng, 6), examples(rng, 3)
    tx, x = descriptors(train, test)
    z_hat = regressor_predictions(GRID, tx, np.array([int(e.demo.indices[0]) for e in train]), x)
    values = GRID.values()
    for i, c in enumerate(baseline_costs(GRID, train, test)["regressor"]):
        d = [np.sum((encode(GRID, values[k : k + 1])[0] - z_hat[i]) ** 2) for k in range(GRID.size)]
        assert int(np.argmin(c)) == int(np.argmin(d))
    one = encode(GRID, np.array([[np.pi / 2, GRID.max_spread, GRID.max_standoff]]))[0]
    assert one == pytest.approx([0.0, 1.0, 1.0, 1.0], abs=1e-12)


@pytest.mark.slow
def test_evaluate_reports_the_baselines(tmp_path):
    from omegaconf import OmegaConf

    from learch_torch.apps.common import load_trained
    from learch_torch.apps.evaluate import evaluate

    ck = train_run(
        ["experiment=grasp", "seed=3", *QUICK, f"task.cache_dir={tmp_path / 'cache'}"], tmp_path / "run"
    )
    cfg = OmegaConf.create(
        {"checkpoint": str(ck), "split": "test", "device": "cpu", "threads": 1, "task": None}
    )
    metrics = evaluate(cfg)
    task = load_trained(str(ck)).task
    test = task.examples("test")
    rules = baseline_costs(task.grid, list(task.examples("train")), list(test))
    for name, costs in rules.items():
        want = per_example(task, test, costs)
        got = metrics[f"baseline_{name}"]
        assert got["fingertip_loss_cm"] == pytest.approx(want["fingertip_loss_cm"].mean())
        assert got["force_closure"] == pytest.approx(want["force_closure"].mean())
    assert {"baseline_uniform", "baseline_fixed_cell"} <= set(metrics)


@pytest.mark.slow
def test_quick_run_writes_the_table(tmp_path):
    r = run_quick("repro_grasp_baselines.py", tmp_path)
    table = (tmp_path / "table.md").read_text()
    assert "python" in table and "regressor" in table and "paired SE" in table
    assert set(r["means"]) == {"learned", "fixed_cell", "nearest_neighbour", "regressor"}
    assert r["seeds"] == [0] and r["quick"] is True
    assert len(r["paired"]) == 3 * 2


@pytest.mark.slow
def test_quick_curve_writes_every_size(tmp_path):
    import json

    from learch_torch.experiments.grasp_baselines import main

    main(["--quick", "--curve", "3", "2", "--out", str(tmp_path), "--cache", str(tmp_path / "cache")])
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["sizes"] == [2, 3] and r["seeds"] == [0]
    assert set(r["curve/learned"]) == {
        f"{n}/{b}" for n in (2, 3) for b in ("fixed_cell", "nearest_neighbour", "regressor")
    }
    items = [len(r[f"size/{n}"]["per_item"][0]["learned"]["fingertip_loss_cm"]) for n in (2, 3)]
    assert items == [2, 2]  # the same test examples at every size
    assert (tmp_path / "curve.png").is_file() and "seed SE" in (tmp_path / "table.md").read_text()
