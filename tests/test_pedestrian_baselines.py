"""The pedestrian baselines against independent oracles: the uniform guess against counted free neighbours, the
shortest-path moves against scipy's Dijkstra, the Markov model's probabilities against transition counts on a
hand-made floor plan, the off-path rate and the validation choice of the smoothing by loops; learch-evaluate
reports them (LEARCH MaxEnt and IOHC checkpoints); the study's --quick run writes its table."""

from collections import Counter

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from test_pedestrian import tiny_root
from test_repro_scripts import run_quick

from learch_torch.experiments.common_baselines import train_run
from learch_torch.experiments.pedestrian_baselines import step_scores
from learch_torch.iohc.grid import NEIGHBOURS
from learch_torch.tasks.pedestrian import PedestrianTask
from learch_torch.tasks.pedestrian.baselines import (
    MARKOV_ALPHAS,
    baseline_policies,
    choose_alpha,
    fit_off_path_rate,
    markov_table,
    shortest_path_moves,
    shortest_path_table,
    transition_counts,
    uniform_table,
)
from learch_torch.tasks.pedestrian.folder import PedestrianRecord
from learch_torch.tasks.pedestrian.tracks import Track

# a hand-made floor plan: 5 x 6 with an outer wall and one pillar; tracks that cross cell (2, 2) several ways
FREE = np.ones((5, 6), bool)
FREE[0, :] = FREE[-1, :] = FREE[:, 0] = FREE[:, -1] = False
FREE[2, 3] = False
TRAIN = [
    [(1, 1), (2, 2), (3, 3), (3, 4)],
    [(1, 1), (2, 2), (1, 3), (1, 4)],
    [(3, 1), (2, 2), (1, 3), (2, 4)],
    [(2, 1), (2, 2), (3, 2)],
]
VAL = [[(1, 1), (2, 2), (1, 3)], [(3, 1), (2, 1), (2, 2), (3, 3)]]


def record(tracks, free=FREE, name="plan"):
    tr = [Track(np.array(t), np.array(t[-1])) for t in tracks]
    return PedestrianRecord(name, free, 0.15, tr)


def moves_of(free, r, c):
    """The free moves of cell (r, c) by a loop over the 8 neighbours."""
    H, W = free.shape
    return [
        k
        for k, (dr, dc) in enumerate(NEIGHBOURS)
        if 0 <= r + dr < H and 0 <= c + dc < W and free[r + dr, c + dc]
    ]


def test_uniform_and_markov_against_counts():
    W = FREE.shape[1]
    uni = uniform_table(FREE)
    counts = Counter()
    for t in TRAIN:
        for a, b in zip(t[:-1], t[1:], strict=True):
            k = [tuple(m) for m in NEIGHBOURS].index((b[0] - a[0], b[1] - a[1]))
            counts[a, k] += 1
    table = markov_table(transition_counts([record(TRAIN)]), FREE, 0.5)
    for r in range(FREE.shape[0]):
        for c in range(W):
            ok = moves_of(FREE, r, c)
            s = r * W + c
            assert np.isneginf(np.delete(uni[s], ok)).all() and np.isneginf(np.delete(table[s], ok)).all()
            if not ok:
                continue
            assert np.exp(uni[s, ok]) == pytest.approx(np.full(len(ok), 1 / len(ok)))
            n = sum(counts[(r, c), k] for k in ok)
            want = [(counts[(r, c), k] + 0.5) / (n + 0.5 * len(ok)) for k in ok]
            assert np.exp(table[s, ok]) == pytest.approx(want)
    # cell (2, 2): 4 visits, 2 moves to (1, 3), 1 to (3, 3), 1 to (3, 2); 7 free moves (the pillar), alpha 0.5
    k13 = [tuple(m) for m in NEIGHBOURS].index((-1, 1))
    assert np.exp(table[2 * W + 2, k13]) == pytest.approx(2.5 / 7.5)
    other = np.zeros_like(FREE)
    other[1:-1, 1:-1] = True  # another floor plan: no counts, the uniform guess
    assert np.allclose(markov_table(transition_counts([record(TRAIN)]), other, 0.5), uniform_table(other))


def test_shortest_path_moves_against_scipy():
    H, W = FREE.shape
    rows, cols, w = [], [], []
    for r in range(H):
        for c in range(W):
            if FREE[r, c]:
                for k in moves_of(FREE, r, c):
                    dr, dc = NEIGHBOURS[k]
                    rows.append(r * W + c)
                    cols.append((r + dr) * W + c + dc)
                    w.append(float(np.hypot(dr, dc)))
    D = dijkstra(csr_matrix((w, (rows, cols)), shape=(H * W, H * W)), indices=[2 * W + 4])[0]
    on = shortest_path_moves(FREE, (2, 4))
    for r in range(H):
        for c in range(W):
            s = r * W + c
            if not FREE[r, c] or s == 2 * W + 4:
                continue
            want = {
                k
                for k in moves_of(FREE, r, c)
                if abs(np.hypot(*NEIGHBOURS[k]) + D[(r + NEIGHBOURS[k][0]) * W + c + NEIGHBOURS[k][1]] - D[s])
                < 1e-9
            }
            assert set(np.flatnonzero(on[s])) == want, (r, c)
    table = shortest_path_table(FREE, (2, 4), 0.2)
    s = 1 * W + 1
    n_on, n_all = on[s].sum(), len(moves_of(FREE, 1, 1))
    assert np.exp(table[s][on[s]]) == pytest.approx(np.full(n_on, 0.8 / n_on))
    assert np.exp(table[s]).sum() == pytest.approx(1.0)
    assert np.exp(table[s][~on[s] & np.isfinite(table[s])]) == pytest.approx(
        np.full(n_all - n_on, 0.2 / (n_all - n_on))
    )


def test_off_path_rate_and_alpha_by_loops():
    rec = record(TRAIN)
    off = informative = 0
    for t in TRAIN:
        on = shortest_path_moves(FREE, t[-1])
        for a, b in zip(t[:-1], t[1:], strict=True):
            s = a[0] * FREE.shape[1] + a[1]
            k = [tuple(m) for m in NEIGHBOURS].index((b[0] - a[0], b[1] - a[1]))
            if on[s].sum() < len(moves_of(FREE, *a)):
                informative += 1
                off += not on[s, k]
    assert fit_off_path_rate([rec]) == pytest.approx(np.clip(off / informative, 1e-6, 1 - 1e-6))
    counts = transition_counts([rec])
    best, score = None, -np.inf
    for a in MARKOV_ALPHAS:
        table = markov_table(counts, FREE, a)
        lp = []
        for t in VAL:
            for x, y in zip(t[:-1], t[1:], strict=True):
                k = [tuple(m) for m in NEIGHBOURS].index((y[0] - x[0], y[1] - x[1]))
                lp.append(table[x[0] * FREE.shape[1] + x[1], k])
        if np.mean(lp) > score:
            best, score = a, np.mean(lp)
    assert choose_alpha(counts, [record(VAL)]) == best
    assert choose_alpha(counts, None) == 1.0


def test_policies_score_as_their_tables():
    pols = baseline_policies([record(TRAIN)], [record(VAL)], [record(VAL)], (1, 2))
    s = step_scores(pols["random"], [np.array(t) for t in VAL])
    assert s["nll_per_step"][0] == pytest.approx(np.log(len(moves_of(FREE, 1, 1))))
    task = PedestrianTask(samples=5)
    m = task.policy_metrics(pols["markov"], [np.array(t) for t in VAL])
    got = step_scores(pols["markov"], [np.array(t) for t in VAL])
    assert m["nll_per_step"] == pytest.approx(got["nll_per_step"].mean())
    assert m["next_step_accuracy"] == pytest.approx(got["next_step_accuracy"].mean())


@pytest.mark.parametrize("run", [["experiment=pedestrian_maxent"], ["experiment=pedestrian_iohc"]])
def test_evaluate_reports_the_baselines(tmp_path, run):
    from omegaconf import OmegaConf

    from learch_torch.apps.evaluate import evaluate

    root = tiny_root(tmp_path / "data")
    small = ["task.samples=10", "regressor.steps=20", "regressor.members=2", "trainer.iterations=2"]
    ck = train_run([*run, f"task.data.root={root}", *small], tmp_path / "run")
    cfg = OmegaConf.create(
        {"checkpoint": str(ck), "split": "test", "device": "cpu", "threads": 1, "task": None}
    )
    metrics = evaluate(cfg)
    task = PedestrianTask(data={"root": str(root)}, samples=10)
    recs = {s: task.records(s) for s in ("train", "val", "test")}
    cells = [tr.cells for r in recs["test"] for tr in r.tracks]
    for name, pols in baseline_policies(recs["train"], recs["val"], recs["test"], task.lags).items():
        got = metrics[f"baseline_{name}"]
        s = step_scores(pols, cells)
        assert got["nll_per_step"] == pytest.approx(s["nll_per_step"].mean())
        assert got["next_step_accuracy"] == pytest.approx(s["next_step_accuracy"].mean())
        assert 0 <= got["coverage"] <= 1
    assert "baseline_uniform" in metrics or "baseline_initial" in metrics  # the task-agnostic ones stay


@pytest.mark.slow
def test_quick_run_writes_the_table(tmp_path):
    pytest.importorskip("jupedsim")
    r = run_quick("repro_pedestrian_baselines.py", tmp_path)
    assert "shortest_path" in (tmp_path / "table.md").read_text()
    methods = {"maxent", "iohc", "random", "uniform_cost", "shortest_path", "markov"}
    assert set(r["means"]) == methods and (r["seeds"], r["quick"]) == ([0], True)
    keys = {
        f"{a}/{b}/{m}"
        for a in ("maxent", "iohc")
        for b in methods - {"maxent", "iohc"}
        for m in r["means"]["iohc"]
    }
    assert set(r["paired"]) == keys
    assert all(np.isfinite(p["mean"]) and p["se"] > 0 for p in r["paired"].values())
