"""Taxi turn prediction: graph Gibbs / IOHC models against scipy Dijkstra, brute-force energies and finite
differences of the NLL; value features and the Markov baseline against hand counts; the generated data, the
folder format and its errors; the task's MaxEnt examples, metrics and predict."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from learch_torch.core.cost_function import CostFunction, Standardizer
from learch_torch.iohc.graph_models import (
    CSRGraph,
    GraphDemos,
    MarkovModel,
    check_trip,
    fit_graph_model,
    log_probs,
    optimal_path_features,
    per_step_nll,
    random_guess_metrics,
    trip_value_features,
    turn_metrics,
)
from learch_torch.iohc.objectives import nll
from learch_torch.iohc.optimize import GibbsModel
from learch_torch.tasks.taxi import TaxiTask
from learch_torch.tasks.taxi.data import GeneratedTaxi, generate, read_split, write
from learch_torch.tasks.taxi.network import generate_network


@pytest.fixture(scope="module")
def small():
    return generate(GeneratedTaxi(seed=3, rows=5, cols=5, num_train=40, num_val=20, num_test=20))


def scipy_J(net, costs, goal):
    m = csr_matrix((costs, net.head, net.indptr), shape=(net.num_nodes,) * 2)
    return dijkstra(m.T.tocsr(), indices=goal)


def test_network_connected_features_positive():
    net = generate_network(np.random.default_rng(0), 6, 7)
    assert net.num_nodes == 42
    f = net.features(True)
    assert f.shape == (net.num_edges, 6 + net.num_edges) and (f >= 0).all() and (net.length > 0).all()
    J = scipy_J(net, net.length, 0)
    assert np.isfinite(J).all()  # strongly connected (two-way roads)
    rev = net.graph.edge_between(net.head, net.tail)
    assert (rev >= 0).all() and (net.road[rev] == net.road).all()


def test_optimal_path_features_against_scipy(small):
    net = small.network
    f = net.features(True)
    w = np.random.default_rng(1).uniform(0.1, 2.0, f.shape[1])
    c = f @ w
    for goal in (0, 7, net.num_nodes - 1):
        J, Fs = optimal_path_features(net.graph, c, f, goal)
        np.testing.assert_allclose(J, scipy_J(net, c, goal), rtol=1e-10)
        np.testing.assert_allclose(Fs @ w, J, rtol=1e-9, atol=1e-12)  # J == F*_M w


def test_value_features_by_hand():
    # a 4-cycle 0-1-2-3-0 with both directions, driven once round and one segment again
    ip = np.array([0, 2, 4, 6, 8])
    head = np.array([1, 3, 0, 2, 1, 3, 0, 2])
    road = np.array([0, 3, 0, 1, 1, 2, 3, 2])
    g = CSRGraph(ip, head, road)
    nodes = np.array([0, 1, 2, 3, 0, 1])
    acts, valid, fv = trip_value_features(g, nodes)
    for t in range(len(nodes) - 1):
        taken_roads = {road[g.edge_between(nodes[k : k + 1], nodes[k + 1 : k + 2])[0]] for k in range(t)}
        for a in range(2):
            e = acts[t, a]
            assert fv[t, a, 0] == float(road[e] in taken_roads)
            assert fv[t, a, 1] == float(head[e] in set(nodes[: t + 1].tolist()))
    assert valid.all()
    with pytest.raises(ValueError, match=r"no road segment from node 0 to node 2 \(step 1\)"):
        check_trip(g, [1, 0, 2], "trip")
    with pytest.raises(ValueError, match=r"node 1 \(9\) is not in \[0, 4\)"):
        check_trip(g, [1, 9], "trip")


def test_gibbs_iohc_probabilities_brute_force(small):
    net = small.network
    trips = [n for _, n in small.trips["train"][:6]]
    d = GraphDemos(net.graph, net.features(), trips)
    rng = np.random.default_rng(2)
    m = GibbsModel("iohc", rng.uniform(0.5, 2, 6), np.array([0.7, 1.3]), ())
    lp = log_probs(d, m)
    c = net.features() @ m.w_c
    row = 0
    for nodes in trips:
        J = scipy_J(net, c, nodes[-1])
        for t in range(len(nodes) - 1):
            out = np.arange(net.indptr[nodes[t]], net.indptr[nodes[t] + 1])
            driven = {
                net.road[net.graph.edge_between(nodes[k : k + 1], nodes[k + 1 : k + 2])[0]] for k in range(t)
            }
            e = np.array(
                [
                    c[a]
                    + J[net.head[a]]
                    + 0.7 * (net.road[a] in driven)
                    + 1.3 * (net.head[a] in nodes[: t + 1])
                    for a in out
                ]
            )
            p = np.exp(-e) / np.exp(-e).sum()
            np.testing.assert_allclose(np.exp(lp[row, : len(out)]), p, rtol=1e-9)
            assert np.isneginf(lp[row, len(out) :]).all()
            row += 1


def test_nll_gradient_finite_differences(small):
    net = small.network
    d = GraphDemos(net.graph, net.features(), [n for _, n in small.trips["train"][:10]])
    rng = np.random.default_rng(4)
    wc, wv = rng.uniform(0.5, 2, 6), np.array([1.0, 0.5])
    b = d.batch(wc)
    tc, tv = torch.tensor(wc, requires_grad=True), torch.tensor(wv, requires_grad=True)
    nll(b, tv, tc).backward()

    def f(wc_, wv_):
        return float(nll(d.batch(wc_), torch.tensor(wv_), torch.tensor(wc_)))

    eps = 1e-6
    for i in range(6):
        e = np.zeros(6)
        e[i] = eps
        assert (f(wc + e, wv) - f(wc - e, wv)) / (2 * eps) == pytest.approx(
            float(tc.grad[i]), rel=1e-4, abs=1e-6
        )
    for i in range(2):
        e = np.zeros(2)
        e[i] = eps
        assert (f(wc, wv + e) - f(wc, wv - e)) / (2 * eps) == pytest.approx(
            float(tv.grad[i]), rel=1e-4, abs=1e-6
        )


def test_markov_and_random_by_hand(small):
    net = small.network
    tr = GraphDemos(net.graph, net.features(), [n for _, n in small.trips["train"]])
    te = GraphDemos(net.graph, net.features(), [n for _, n in small.trips["test"]])
    mk = MarkovModel.fit(tr, alpha=0.5)
    lp = mk.log_probs(te)
    k = 3  # a test decision with a previous segment: counts of (that segment -> each out-segment) in train
    while te.last_edge[k] < 0:
        k += 1
    prev, acts = te.last_edge[k], te.actions[k][te.valid[k]]
    cnt = np.array(
        [sum(1 for j in range(tr.num_steps) if tr.last_edge[j] == prev and tr.taken[j] == a) for a in acts]
    )
    np.testing.assert_allclose(np.exp(lp[k, : len(acts)]), (cnt + 0.5) / (cnt + 0.5).sum())
    r = random_guess_metrics(te)
    assert r["accuracy"] == pytest.approx(np.mean(1 / te.valid.sum(1)))
    uniform = np.where(te.valid, -np.log(te.valid.sum(1, keepdims=True)), -np.inf)
    assert turn_metrics(uniform, te.chosen)["log_prob"] == pytest.approx(r["log_prob"])


def test_fit_iohc_beats_gibbs_on_held_out(small):
    net = small.network
    demos = {s: GraphDemos(net.graph, net.features(), [n for _, n in t]) for s, t in small.trips.items()}
    fits = {
        k: fit_graph_model(demos["train"], model=k, iterations=12, lr=0.3, val=demos["val"])
        for k in ("gibbs", "iohc")
    }
    for f in fits.values():
        assert min(r["val_nll_per_step"] for r in f.history) < f.history[0]["val_nll_per_step"] + 1e-12
    assert per_step_nll(fits["iohc"].model, demos["test"]) < per_step_nll(fits["gibbs"].model, demos["test"])
    assert (fits["iohc"].model.w_v > 1).all()  # drivers avoid revisits: value weights grow
    with pytest.raises(ValueError, match="model must be gibbs or iohc"):
        fit_graph_model(demos["train"], model="maxent")


def test_data_roundtrip_and_errors(small, tmp_path):
    write(small, tmp_path)
    trips = read_split(tmp_path, "train", small.network)
    assert all(
        (a == b).all() and d1 == d2 for (d1, a), (d2, b) in zip(trips, small.trips["train"], strict=True)
    )
    doc = json.loads((tmp_path / "val.json").read_text())
    doc["trips"][2]["nodes"] = [0, 0]
    (tmp_path / "val.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"val.json: trip 2: no road segment from node 0 to node 0"):
        read_split(tmp_path, "val", small.network)
    with pytest.raises(FileNotFoundError, match="network.json does not exist"):
        _ = TaxiTask(data={"root": str(tmp_path / "nope")}).network


def test_task_examples_metrics_predict():
    gen = {"seed": 1, "rows": 4, "cols": 4, "num_train": 8, "num_val": 4, "num_test": 4}
    task = TaxiTask(data={"generated": gen})
    ex = task.examples("train")
    assert len(ex) == 8 and "8 trips" in task.describe("train")
    model = CostFunction(Standardizer(6))  # all costs 1
    costs = [np.ones(task.network.num_edges)] * len(ex)
    m = task.metrics(ex, costs, [e.planner.plan(c) for e, c in zip(ex, costs, strict=True)])
    assert 0 <= m["turn_accuracy"] <= 1 and m["turn_log_prob"] < 0
    trip = task.trips("test")[0]
    out = task.predict(model, {"trip": trip[:2].tolist(), "destination": int(trip[-1])})
    probs = [t["probability"] for t in out.answer["next_turn"]]
    assert sum(probs) == pytest.approx(1.0) and probs == sorted(probs, reverse=True)
    pic = out.pictures["network"]
    assert (
        pic.shape[2] == 3 and pic.shape[0] > 400 and pic.shape[1] > 400
    )  # 400 x 400 inside title and legend
    with pytest.raises(ValueError, match=r"unknown query keys \['goal'\]"):
        task.predict(model, {"trip": [0], "destination": 3, "goal": 1})
    with pytest.raises(ValueError, match="destination must be an intersection id"):
        task.predict(model, {"trip": [0], "destination": 99})
    with pytest.raises(ValueError, match="fits itself .* no LEARCH examples"):
        TaxiTask(model="iohc", data={"generated": gen}).examples("train")
    with pytest.raises(ValueError, match="task.features must be one of"):
        TaxiTask(features="all")
    with pytest.raises(ValueError, match=r"task.fit has unknown keys \['step'\]"):
        TaxiTask(model="iohc", fit={"step": 0.1})
    with pytest.raises(ValueError, match="task.model must be one of"):
        TaxiTask(model="markov")


def test_next_turn_of_a_trip_so_far_equals_the_decision_inside_the_trip(small):
    """The prediction-time distribution (trip so far + destination) is the training-time one of that decision."""
    from learch_torch.iohc.graph_models import next_turn_log_probs
    from learch_torch.iohc.optimize import GibbsModel

    net, trips = small.network, [n for _, n in small.trips["train"]]
    rng = np.random.default_rng(3)
    for kind in ("gibbs", "iohc"):
        model = GibbsModel(kind, rng.uniform(0.5, 2, 6), rng.uniform(0.5, 3, 2), ())
        demos = GraphDemos(net.graph, net.features(), trips[:5])
        lp = log_probs(demos, model)
        row = 0
        for trip in demos.trips:
            for t in range(len(trip) - 1):
                acts, got = next_turn_log_probs(
                    net.graph, net.features(), model, trip[: t + 1], int(trip[-1])
                )
                k = len(acts)
                assert np.array_equal(acts, demos.actions[row, :k])
                np.testing.assert_allclose(got, lp[row, :k], rtol=1e-10, atol=1e-12)
                row += 1


def test_task_fit_reports_validation_metrics_and_restores(small):
    from learch_torch.core.task import FitRun

    gen = {"seed": 1, "rows": 4, "cols": 4, "num_train": 10, "num_val": 5, "num_test": 5}
    task = TaxiTask(model="iohc", features="full", data={"generated": gen})
    rows = [(r.t, r.row, r.model) for r in task.fit_steps(FitRun(3, 0, 1))]
    last = rows[-1][2]
    val = task.demos("val")
    assert [t for t, _, _ in rows] == [0, 1, 2, 3]
    for _, row, model in rows:
        lp = log_probs(val, model)
        assert row["val/nll_per_step"] == pytest.approx(-lp[np.arange(val.num_steps), val.chosen].mean())
        assert row["val/objective"] == row["val/nll_per_step"] == -row["val/turn_log_prob"]
    assert rows[0][2].w_c[6:] == pytest.approx(0.01)  # task.fit.init_segment
    m = task.evaluate_fitted(task.fitted_from_state(last.state_dict()), "test")
    assert m["next_step_accuracy"] == m["turn_accuracy"] and m["turns"] > 0
    with pytest.raises(ValueError, match="task.features=basic has 6 cost features"):
        TaxiTask(model="iohc", data={"generated": gen}).fitted_from_state(last.state_dict())


def test_a_resumed_task_fit_equals_the_uninterrupted_one(small):
    """The Adam moments and log-weights reported after iteration 2 continue the fit bit for bit."""
    from learch_torch.core.task import FitResume, FitRun

    gen = {"seed": 1, "rows": 4, "cols": 4, "num_train": 10, "num_val": 5, "num_test": 5}
    task = TaxiTask(model="iohc", features="full", data={"generated": gen})
    full = [(r.t, r.row, r.model, r.state) for r in task.fit_steps(FitRun(5, 0, 1))]
    t, _, model, state = full[2]
    assert state["done"] == 2 and set(state) == {"done", "theta_c", "theta_v", "adam"}
    resume = FitResume(t, task.fitted_from_state(model.state_dict()), state)
    rest = [(r.t, r.row, r.model) for r in task.fit_steps(FitRun(5, 0, 1, resume))]
    assert [r[0] for r in rest] == [3, 4, 5]
    for a, b in zip(full[3:], rest, strict=True):
        assert a[1]["val/objective"] == b[1]["val/objective"]
        assert np.array_equal(a[2].w_c, b[2].w_c) and np.array_equal(a[2].w_v, b[2].w_v)


def test_maxent_trip_nll_is_the_sum_of_its_turns_and_its_gradient_matches_finite_differences(small):
    """-log P(trip) under the MaxEnt path distribution = sum of -log p(turn) of the soft-value policy, and the
    gradient from expected traversals equals central differences."""
    from learch_torch.iohc.graph_models import maxent_log_probs, maxent_nll_and_gradient

    net = small.network
    demos = GraphDemos(net.graph, net.features(), [n for _, n in small.trips["train"][:8]])
    w = np.random.default_rng(0).uniform(0.5, 2.0, 6)
    for T in (1.0, 0.5):
        total, grad = maxent_nll_and_gradient(demos, w, T)
        lp = maxent_log_probs(demos, w, T)
        assert total == pytest.approx(-lp[np.arange(demos.num_steps), demos.chosen].sum(), rel=1e-8)
        for j in range(6):
            e = np.zeros(6)
            e[j] = 1e-6
            fd = (
                maxent_nll_and_gradient(demos, w + e, T)[0] - maxent_nll_and_gradient(demos, w - e, T)[0]
            ) / 2e-6
            assert grad[j] == pytest.approx(fd, rel=1e-4, abs=1e-6)
    assert maxent_nll_and_gradient(demos, w * 1e-3, 1.0) is None  # costs too small: the path sum diverges


def test_taxi_raises_the_planning_packages_one_soft_plan_diverged_error():
    from learch_torch.planning import SoftGraphPlanner as planning_planner
    from learch_torch.planning import SoftPlanDivergedError
    from learch_torch.tasks import taxi
    from learch_torch.tasks.taxi import task as taxi_task

    assert taxi_task.SoftPlanDivergedError is SoftPlanDivergedError
    assert taxi.SoftGraphPlanner is planning_planner  # the old import path keeps working
