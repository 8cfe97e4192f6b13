"""Turn costs on the taxi task's line graph (task.turn_features=true): the line graph against a brute-force
construction, turn angles by hand on a + and a T junction, the line-graph policies with zero turn weights
against the node graph's (an independent oracle of the conversion), left-turn-averse drivers learned better
with turn features, and the CLI end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_runner import run_tools

from learch_torch.iohc.graph_models import CSRGraph, GraphDemos, log_probs, next_turn_log_probs
from learch_torch.iohc.optimize import GibbsModel
from learch_torch.tasks.taxi import TaxiTask
from learch_torch.tasks.taxi.drivers import DriverConfig
from learch_torch.tasks.taxi.turns import (
    LEFT,
    RIGHT,
    STRAIGHT,
    U_TURN,
    line_graph,
    line_next_turn_log_probs,
    segment_directions,
)


def _csr(xy, pairs):
    """The graph, heads and tails of directed segments ``pairs`` sorted by tail then head."""
    pairs = sorted(pairs)
    tail = np.array([a for a, _ in pairs])
    head = np.array([b for _, b in pairs])
    indptr = np.r_[0, np.cumsum(np.bincount(tail, minlength=len(xy)))]
    return CSRGraph(indptr, head, np.arange(head.size)), head, tail


def _two_way(edges):
    return [p for a, b in edges for p in ((a, b), (b, a))]


def test_line_graph_equals_brute_force_on_a_small_network():
    xy = np.array([[0, 0], [1, 0], [2, 0], [1, 1], [0, 1]], float)
    pairs = [*_two_way([(0, 1), (1, 2), (1, 3), (3, 4)]), (4, 0)]  # 4 -> 0 one way
    graph, head, tail = _csr(xy, pairs)
    line = line_graph(graph, segment_directions(xy, tail, head))
    E = head.size
    brute = [(a, b) for a in range(E) for b in range(E) if head[a] == tail[b]]
    assert list(zip(line.turn_from.tolist(), line.turn_to.tolist(), strict=True)) == brute
    assert (
        line.turn_ptr.tolist()
        == np.r_[0, np.cumsum([sum(1 for x, _ in brute if x == a) for a in range(E)])].tolist()
    )
    assert line.u_turn.tolist() == [bool(head[b] == tail[a]) for a, b in brute]
    for g in range(len(xy)):  # the planning graph toward g, as (source, target, element) triples
        sub = line.toward(g)
        src = np.repeat(np.arange(sub.indptr.size - 1), np.diff(sub.indptr))
        got = sorted(zip(src.tolist(), sub.head.tolist(), sub.elements.tolist(), strict=True))
        T = len(brute)
        want = [(a, b, k) for k, (a, b) in enumerate(brute) if head[a] != g]
        want += [(E + tail[b], b, T + b) for b in range(E)]
        want += [(a, E + len(xy), T + E + a) for a in range(E) if head[a] == g]
        assert got == sorted((int(x), int(y), int(z)) for x, y, z in want)


def test_turn_angles_by_hand_on_a_plus_and_a_t_junction():
    """Left is +pi/2, right -pi/2 (counter-clockwise positive, x east, y north), straight 0, a U-turn pi."""
    xy = np.array([[0, 0], [0, 1], [1, 0], [0, -1], [-1, 0]], float)  # centre, north, east, south, west
    for arms, cases in (
        ([1, 2, 3, 4], {(3, 1): (0.0, STRAIGHT), (3, 4): (np.pi / 2, LEFT), (3, 2): (-np.pi / 2, RIGHT),
                        (3, 3): (np.pi, U_TURN), (4, 3): (-np.pi / 2, RIGHT), (2, 1): (-np.pi / 2, RIGHT)}),
        ([2, 3, 4], {(4, 2): (0.0, STRAIGHT), (4, 3): (-np.pi / 2, RIGHT), (3, 4): (np.pi / 2, LEFT),
                     (3, 2): (-np.pi / 2, RIGHT), (2, 3): (np.pi / 2, LEFT)}),
    ):  # fmt: skip
        graph, head, tail = _csr(xy, _two_way([(0, k) for k in arms]))
        line = line_graph(graph, segment_directions(xy, tail, head))
        seg = {(int(t), int(h)): e for e, (t, h) in enumerate(zip(tail, head, strict=True))}
        for (frm, to), (angle, kind) in cases.items():
            a, b = seg[(frm, 0)], seg[(0, to)]
            k = int(np.flatnonzero((line.turn_from == a) & (line.turn_to == b))[0])
            assert (
                abs(abs(line.angle[k]) - abs(angle)) < 1e-12
                and np.sign(line.angle[k]) == np.sign(angle)
                or (kind == U_TURN and abs(abs(line.angle[k]) - np.pi) < 1e-12)
            )
            assert line.bins[k] == kind and line.u_turn[k] == (frm == to)


def test_a_curved_street_turns_by_its_end_bearing_not_its_chord():
    """An OSM geometry: the street 1 -> 0 arrives heading east although its chord heads south-east."""
    xy = np.array([[0, 0], [-1, 1], [1, 0]], float)
    graph, head, tail = _csr(xy, _two_way([(0, 1), (0, 2)]))
    seg = {(int(t), int(h)): e for e, (t, h) in enumerate(zip(tail, head, strict=True))}
    e = seg[(1, 0)]
    pieces = (
        np.array([[-1, 1], [-1, 0]], float),
        np.array([[-1, 0], [0, 0]], float),
        np.array([e, e]),
        np.array([0.0, 1.0]),
    )
    straight = line_graph(graph, segment_directions(xy, tail, head))
    curved = line_graph(graph, segment_directions(xy, tail, head, pieces))
    k = int(np.flatnonzero((straight.turn_from == e) & (straight.turn_to == seg[(0, 2)]))[0])
    assert straight.angle[k] == pytest.approx(np.pi / 4) and curved.angle[k] == pytest.approx(0.0, abs=1e-12)
    assert curved.bins[k] == STRAIGHT


@pytest.fixture(scope="module")
def tasks():
    gen = {"seed": 2, "rows": 5, "cols": 5, "num_train": 20, "num_val": 10, "num_test": 10}
    return TaxiTask(data={"generated": gen}), TaxiTask(data={"generated": gen}, turn_features=True)


def test_zero_turn_weights_give_the_node_graph_policy(tasks):
    """With every turn costing its entered segment's cost (the exit edges any constant), the line-graph MaxEnt,
    Gibbs and IOHC turn probabilities are the node graph's, decision by decision and at prediction time."""
    node, turns = tasks
    line, E = turns.line, node.network.num_edges
    rng = np.random.default_rng(0)
    c = rng.uniform(0.3, 2.0, E)
    c_line = np.r_[c[line.turn_to], c, np.full(E, 0.37)]
    for nodes in node.trips("train"):
        a, b = node.turn_log_probs(c, nodes)[0], turns.turn_log_probs(c_line, nodes)[0]
        assert np.array_equal(np.isfinite(a), np.isfinite(b))
        np.testing.assert_allclose(b[np.isfinite(b)], a[np.isfinite(a)], rtol=0, atol=1e-9)
        for t in range(len(nodes) - 1):
            q, d = nodes[: t + 1], int(nodes[-1])
            x, y = node.turn_log_probs_for(c, q, d)[0], turns.turn_log_probs_for(c_line, q, d)[0]
            np.testing.assert_allclose(np.exp(y), np.exp(x), rtol=0, atol=1e-9)
    seg = node.segment_features()
    w, w_v = rng.uniform(0.5, 2.0, 6), np.array([1.5, 0.7])
    trips = node.trips("train")
    for kind in ("gibbs", "iohc"):
        on_nodes = log_probs(GraphDemos(node.network.graph, seg, trips), GibbsModel(kind, w, w_v, ()))
        on_line = log_probs(turns.demos("train"), GibbsModel(kind, np.r_[w, np.zeros(5)], w_v, ()))
        np.testing.assert_allclose(np.exp(on_line), np.exp(on_nodes), rtol=0, atol=1e-9)
        model = GibbsModel(kind, np.r_[w, rng.uniform(0.1, 1.0, 5)], w_v, ())
        demos, row = turns.demos("train"), 0
        lp = log_probs(demos, model)
        for trip in demos.trips[:4]:  # prediction time: the decision inside the trip
            for t in range(len(trip) - 1):
                acts, got = line_next_turn_log_probs(
                    turns.line, node.network.graph, turns.cost_features(), model, trip[: t + 1], int(trip[-1])
                )
                np.testing.assert_allclose(np.exp(got), np.exp(lp[row, : len(acts)]), rtol=0, atol=1e-12)
                row += 1
        ref = next_turn_log_probs(
            node.network.graph, seg, GibbsModel(kind, w, w_v, ()), trips[0][:2], int(trips[0][-1])
        )
        zero = line_next_turn_log_probs(
            turns.line, node.network.graph, turns.cost_features(), GibbsModel(kind, np.r_[w, np.zeros(5)], w_v, ()),
            trips[0][:2], int(trips[0][-1]),
        )  # fmt: skip
        np.testing.assert_allclose(np.exp(zero[1]), np.exp(ref[1]), atol=1e-12)


def test_maxent_predict_on_the_line_graph(tasks):
    """learch-predict's answer with turn features: the distribution of that decision inside a trip."""
    from learch_torch.core.cost_function import CostFunction, Standardizer

    _, turns = tasks
    model = CostFunction(Standardizer(turns.cost_features().shape[1]))  # all costs 1
    trip = turns.trips("test")[0]
    out = turns.predict(model, {"trip": trip[:3].tolist(), "destination": int(trip[-1])})
    logp, _, acts = turns.turn_log_probs(np.ones(turns.line.num_elements), trip)
    want = {
        int(acts[2, k]): float(np.exp(logp[2, k])) for k in range(acts.shape[1]) if np.isfinite(logp[2, k])
    }
    got = {t["segment"]: t["probability"] for t in out.answer["next_turn"]}
    assert got == pytest.approx(want, abs=1e-12) and out.pictures["network"].shape[2] == 3


def test_the_line_planner_is_the_trip_nll_and_its_gradient(tasks):
    """The trip's cost minus the example's soft value is T x its NLL (the sum of its turns' -log p), and the
    planner's visitation is the soft value's gradient (central differences)."""
    _, turns = tasks
    ex = turns.examples("train")
    rng = np.random.default_rng(1)
    costs = rng.uniform(0.5, 2.0, turns.line.num_elements)
    for e in list(ex)[:5]:
        plan = e.planner.plan(costs)
        logp, chosen, _ = turns.turn_log_probs(costs, e.info["nodes"])
        nll = -logp[np.arange(len(chosen)), chosen].sum()
        assert (e.demo.dot(costs) - plan.value) / turns.temperature == pytest.approx(nll, rel=1e-7)
        assert plan.path[0] == e.info["nodes"][0] and plan.path[-1] == e.info["nodes"][-1]
        dense = plan.visitation.dense(turns.line.num_elements)
        for k in (*plan.visitation.indices[:3].tolist(), int(np.argmin(dense))):  # central differences
            h = np.zeros_like(costs)
            h[k] = 1e-6
            fd = (e.planner.plan(costs + h).value - e.planner.plan(costs - h).value) / 2e-6
            assert dense[k] == pytest.approx(fd, rel=1e-4, abs=1e-7)


def test_left_turn_averse_drivers_are_learned_better_with_turn_features():
    """Held-out turn accuracy of the IOHC fit with and without turn features, one seed (docs/results/taxi.md
    has three)."""
    from learch_torch.iohc.graph_models import fit_graph_model
    from learch_torch.tasks.taxi.task import _turns

    gen = {
        "seed": 4,
        "rows": 5,
        "cols": 5,
        "num_train": 60,
        "num_val": 20,
        "num_test": 60,
        "drivers": {"left_turn": 2.0},
    }
    acc = {}
    for tf in (False, True):
        t = TaxiTask(model="iohc", data={"generated": gen}, turn_features=tf)
        fit = fit_graph_model(
            t.demos("train"), model="iohc", iterations=40, val=t.demos("val"), init_c=t.initial_model().w_c
        )
        test = t.demos("test")
        acc[tf] = _turns(log_probs(test, fit.model), test.chosen)["turn_accuracy"]
    assert acc[True] > acc[False] + 0.04, acc
    with pytest.raises(ValueError, match="drivers.left_turn must be >= 0"):
        DriverConfig(left_turn=-1.0)
    with pytest.raises(ValueError, match="task.turn_features must be true or false"):
        TaxiTask(turn_features="yes")  # type: ignore[arg-type]


def test_train_evaluate_predict_with_turn_features_from_the_cli(tmp_path):
    run = tmp_path / "run"
    data = ["task.data.generated.rows=4", "task.data.generated.cols=4", "task.data.generated.num_train=8",
            "task.data.generated.num_val=4", "task.data.generated.num_test=4"]  # fmt: skip
    common = ["task=taxi", "task.turn_features=true", *data, "+task.data.generated.drivers.left_turn=2"]
    jobs = [
        ("train", [*common, "task.model=iohc", "trainer.iterations=3", "logger=none", f"hydra.run.dir={run}"], tmp_path),
        ("evaluate", [f"checkpoint={run / 'checkpoints' / 'best.pt'}", "split=test"], tmp_path),
        ("predict", [f"checkpoint={run / 'checkpoints' / 'best.pt'}", "trip=[0,1]", "destination=15", "out_dir=pred"], tmp_path),
        ("train", [*common, "learner.objective_kind=nll", "trainer.iterations=1", "logger=none", f"hydra.run.dir={tmp_path / 'me'}"], tmp_path),
    ]  # fmt: skip
    train, evaluate, predict, maxent = run_tools(jobs, tmp_path / "jobs.json")
    for r in (train, evaluate, predict, maxent):
        assert r["rc"] == 0, r["stderr"]
    assert '"turn_accuracy"' in evaluate["stdout"] and '"baseline_markov"' in evaluate["stdout"]
    answer = json.loads((tmp_path / "pred" / "prediction.json").read_text())
    assert sum(t["probability"] for t in answer["next_turn"]) == pytest.approx(1.0)
    assert (tmp_path / "me" / "checkpoints" / "best.pt").is_file()


def test_osm_streets_turn_by_their_geometry_and_train_on_the_line_graph(tmp_path):
    """On the OSM fixture the turn angles come from the streets' end bearings (its curved street turns
    differently from its chord), and the MaxEnt examples of the line graph equal the node graph's policy at zero
    turn weights."""
    pytest.importorskip("osmnx")
    from learch_torch.tasks.taxi import osm_fixture

    root = tmp_path / "data"
    osm_fixture.write_fixture(root)
    data = {"root": str(root), "format": "osm"}
    node, turns = TaxiTask(data=data), TaxiTask(data=data, turn_features=True)
    turns._data = node.data  # matched once
    net, line = node.network, turns.line
    chord = line_graph(net.graph, segment_directions(net.xy, net.tail, net.head))
    assert np.abs(line.angle - chord.angle).max() > 0.1  # the curved street
    two_way = net.graph.edge_between(net.head, net.tail) >= 0  # all but the one-way street
    assert np.array_equal(line.u_turn, chord.u_turn) and line.u_turn.sum() == two_way.sum() < net.num_edges
    c = 20.0 * net.length + 1.0
    c_line = np.r_[c[line.turn_to], c, np.zeros(net.num_edges)]
    for nodes in node.trips("val"):
        a, b = node.turn_log_probs(c, nodes)[0], turns.turn_log_probs(c_line, nodes)[0]
        np.testing.assert_allclose(np.exp(b), np.exp(a), rtol=0, atol=1e-9)
    ex = turns.examples("val")
    m = turns.metrics(ex, [c_line] * len(ex), [e.planner.plan(c_line) for e in ex])
    assert m == pytest.approx(
        node.metrics(node.examples("val"), [c] * len(ex), [e.planner.plan(c) for e in node.examples("val")])
    )


def test_a_converted_osm_folder_keeps_the_streets_turn_angles(tmp_path):
    """learch-make-data taxi --from-osm saves each segment's end directions in network.json, so turn features
    read from the converted folder equal those of the OSM folder (not the chords); a wrong shape is one line."""
    pytest.importorskip("osmnx")
    from learch_torch.tasks.taxi import osm_fixture
    from learch_torch.tasks.taxi.make_data import main as make_data

    root, out = tmp_path / "data", tmp_path / "converted"
    osm_fixture.write_fixture(root)
    assert make_data(["--from-osm", str(root), "--out", str(out)]) == 0
    osm = TaxiTask(data={"root": str(root), "format": "osm"}, turn_features=True)
    converted = TaxiTask(data={"root": str(out)}, turn_features=True)
    np.testing.assert_allclose(converted.line.angle, osm.line.angle, rtol=0, atol=1e-12)
    assert np.array_equal(converted.line.bins, osm.line.bins)
    doc = json.loads((out / "network.json").read_text())
    doc["directions"] = doc["directions"][:-1]
    (out / "network.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"network.json: directions must be finite .* one per segment"):
        _ = TaxiTask(data={"root": str(out)}, turn_features=True).line
