"""The taxi baselines against independent oracles: the Markov model's probabilities against transition counts on a
hand-made network, the shortest-path slots against scipy's Dijkstra, the off-path rate and the validation choice
of the smoothing by loops; learch-evaluate reports them (LEARCH MaxEnt and IOHC checkpoints); the study's --quick
run writes its table."""

from collections import Counter

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from test_repro_scripts import run_quick

from learch_torch.experiments.common_baselines import train_run
from learch_torch.experiments.taxi_baselines import QUICK, maxent_log_probs
from learch_torch.iohc.graph_models import CSRGraph, GraphDemos, random_guess_metrics
from learch_torch.tasks.taxi import TaxiTask
from learch_torch.tasks.taxi.baselines import (
    MARKOV_ALPHAS,
    baseline_log_probs,
    choose_markov,
    decision_scores,
    fit_off_path_rate,
    shortest_path_log_probs,
    shortest_path_slots,
)

# a hand-made network: a square 0-1-2-3 with two-way sides and one diagonal 0 -> 2
EDGES = [(0, 1), (0, 3), (0, 2), (1, 0), (1, 2), (2, 1), (2, 3), (3, 0), (3, 2)]
TRAIN = [[0, 1, 2, 3], [0, 1, 2], [0, 3, 2], [1, 2, 3], [0, 1, 0, 3]]
VAL = [[0, 1, 2, 3], [1, 0, 2]]


def square() -> CSRGraph:
    heads = [h for _, h in EDGES]
    indptr = np.r_[0, np.cumsum(np.bincount([t for t, _ in EDGES], minlength=4))]
    return CSRGraph(indptr, np.array(heads), np.arange(len(EDGES)))


def demos_of(graph: CSRGraph, trips: list[list[int]]) -> GraphDemos:
    return GraphDemos(graph, np.ones((graph.num_edges, 1)), [np.array(t) for t in trips])


def hand_markov(trips, u_prev, u, alpha):
    """p(next node | previous node, node) from transition counts by dict, + alpha per out-neighbour; a trip's first
    turn is conditioned on its start node (previous node None)."""
    counts = Counter()
    for t in trips:
        for k in range(len(t) - 1):
            counts[(t[k - 1] if k else None, t[k], t[k + 1])] += 1
    outs = [h for (a, h) in EDGES if a == u]
    total = sum(counts[(u_prev, u, h)] for h in outs) + alpha * len(outs)
    return {h: (counts[(u_prev, u, h)] + alpha) / total for h in outs}


def test_markov_probabilities_are_smoothed_transition_counts():
    g = square()
    train, test = demos_of(g, TRAIN), demos_of(g, [[0, 1, 2, 1, 0], [3, 0, 1]])
    model = choose_markov(train, None)  # no validation turns: alpha 1
    logp = model.log_probs(test)
    rows = iter(range(test.num_steps))
    for t in [[0, 1, 2, 1, 0], [3, 0, 1]]:
        for k in range(len(t) - 1):
            row = next(rows)
            want = hand_markov(TRAIN, t[k - 1] if k else None, t[k], 1.0)
            acts = test.actions[row][test.valid[row]]
            got = {
                int(g.head[a]): float(np.exp(lp))
                for a, lp in zip(acts, logp[row][test.valid[row]], strict=True)
            }
            assert got == pytest.approx(want, abs=1e-12)


def test_markov_smoothing_is_chosen_on_validation_by_brute_force():
    g = square()
    train, val = demos_of(g, TRAIN), demos_of(g, VAL)

    def val_log_prob(alpha):
        return np.mean(
            [
                np.log(hand_markov(TRAIN, t[k - 1] if k else None, t[k], alpha)[t[k + 1]])
                for t in VAL
                for k in range(len(t) - 1)
            ]
        )

    want = max(MARKOV_ALPHAS, key=val_log_prob)
    assert choose_markov(train, val).alpha == want


@pytest.fixture(scope="module")
def city():
    task = TaxiTask(
        data={"generated": {"seed": 1, "rows": 4, "cols": 4, "num_train": 12, "num_val": 5, "num_test": 6}}
    )
    net = task.network
    return task, {
        s: GraphDemos(net.graph, net.features(False), task.trips(s)) for s in ("train", "val", "test")
    }


def test_shortest_path_slots_match_scipy_dijkstra(city):
    task, demos = city
    net, d = task.network, demos["test"]
    tail = np.repeat(np.arange(net.num_nodes), np.diff(net.indptr))
    dist = dijkstra(
        csr_matrix((net.length, (tail, net.head)), shape=(net.num_nodes,) * 2)
    )  # (n, n) from -> to
    on = shortest_path_slots(d, net.length)
    for i in range(d.num_steps):
        goal = int(d.goals[d.goal_index[i]])
        acts = d.actions[i][d.valid[i]]
        q = net.length[acts] + dist[net.head[acts], goal]
        assert on[i][d.valid[i]].tolist() == np.isclose(q, q.min(), rtol=1e-9, atol=0).tolist()
        assert not on[i][~d.valid[i]].any()


def test_off_path_rate_and_shortest_path_probabilities(city):
    task, demos = city
    lengths, tr = task.network.length, demos["train"]
    on = shortest_path_slots(tr, lengths)
    off = informative = 0
    for i in range(tr.num_steps):
        if on[i].sum() < tr.valid[i].sum():
            informative += 1
            off += int(not on[i, tr.chosen[i]])
    eps = fit_off_path_rate(tr, lengths)
    assert eps == pytest.approx(off / informative)
    p = np.exp(shortest_path_log_probs(demos["test"], lengths, eps))
    assert p.sum(axis=1) == pytest.approx(np.ones(demos["test"].num_steps))
    on_t = shortest_path_slots(demos["test"], lengths)
    mixed = on_t.sum(axis=1) < demos["test"].valid.sum(axis=1)
    assert (p * on_t).sum(axis=1)[mixed] == pytest.approx(np.full(mixed.sum(), 1 - eps))


def test_random_baseline_and_tie_split_accuracy(city):
    _, demos = city
    rules = baseline_log_probs(
        demos["train"], demos["val"], demos["test"], np.ones(demos["test"].graph.num_edges)
    )
    s = decision_scores(rules["random"], demos["test"].chosen)
    want = random_guess_metrics(demos["test"])
    assert s["turn_accuracy"].mean() == pytest.approx(want["accuracy"])
    assert s["turn_log_prob"].mean() == pytest.approx(want["log_prob"])
    ties = decision_scores(np.log(np.array([[0.4, 0.4, 0.2], [0.5, 0.3, 0.2]])), np.array([1, 1]))
    assert ties["turn_accuracy"].tolist() == [0.5, 0.0]


def test_learned_turn_accuracy_breaks_ties_as_the_baselines_do(city, monkeypatch):
    """A learned policy that ties every turn (uniform over the valid ones) scores the random guess's expected
    accuracy ``mean 1 / |A_t|`` in learch-evaluate's metrics, as the baselines' tie rule does, not first-slot
    wins."""
    task, demos = city
    real = task.turn_log_probs

    def uniform(costs, nodes):
        logp, chosen, acts = real(costs, nodes)
        return np.where(np.isfinite(logp), 0.0, -np.inf), chosen, acts

    monkeypatch.setattr(task, "turn_log_probs", uniform)
    examples = task.examples("test")
    costs = [np.ones(task.network.num_edges)] * len(examples)
    m = task.metrics(examples, costs, [None] * len(examples))
    assert m["turn_accuracy"] == pytest.approx(random_guess_metrics(demos["test"])["accuracy"], abs=1e-12)


@pytest.mark.parametrize("run", [["task=taxi", "learner.objective_kind=nll"], ["experiment=taxi_iohc"]])
def test_evaluate_reports_the_baselines(tmp_path, run):
    from omegaconf import OmegaConf

    from learch_torch.apps.common import load_model
    from learch_torch.apps.evaluate import evaluate

    ck = train_run([*run, "seed=2", *QUICK], tmp_path / "run")
    cfg = OmegaConf.create(
        {"checkpoint": str(ck), "split": "test", "device": "cpu", "threads": 1, "task": None}
    )
    metrics = evaluate(cfg)
    task = load_model(str(ck)).task
    assert isinstance(task, TaxiTask)
    net = task.network
    demos = {s: GraphDemos(net.graph, net.features(False), task.trips(s)) for s in ("train", "val", "test")}
    rules = baseline_log_probs(demos["train"], demos["val"], demos["test"], net.length)
    for name, logp in rules.items():
        s = decision_scores(logp, demos["test"].chosen)
        got = metrics[f"baseline_{name}"]
        assert got["turn_log_prob"] == pytest.approx(s["turn_log_prob"].mean())
        assert got["turn_accuracy"] == pytest.approx(s["turn_accuracy"].mean())
        assert got["nll_per_step"] == pytest.approx(-got["turn_log_prob"])
    if "experiment=taxi_iohc" not in run:  # the study's per-turn scores average to evaluate's metrics
        trained = load_model(str(ck))
        import torch

        costs = (
            trained.model.costs(torch.from_numpy(task.segment_features().astype(np.float32))).detach().numpy()
        )
        s = decision_scores(*maxent_log_probs(task, costs.astype(float), "test"))
        assert s["turn_accuracy"].mean() == pytest.approx(metrics["turn_accuracy"])
        assert s["turn_log_prob"].mean() == pytest.approx(metrics["turn_log_prob"])


def test_quick_run_writes_the_table(tmp_path):
    r = run_quick("repro_taxi_baselines.py", tmp_path)
    table = (tmp_path / "table.md").read_text()
    assert "python" in table and "markov" in table and "paired SE" in table
    assert set(r["means"]) == {"maxent", "iohc", "random", "uniform_cost", "shortest_path", "markov"}
    assert r["seeds"] == [0] and r["quick"] is True
    assert len(r["paired"]) == 2 * 4 * 2
    for p in r["paired"].values():
        assert np.isfinite(p["mean"]) and p["se"] > 0
