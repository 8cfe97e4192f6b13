"""The CSR graph planner against scipy.sparse.csgraph.dijkstra."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from learch_torch.planning import NoPathError, graph_astar, graph_dijkstra


def random_graph(seed, n, density):
    rng = np.random.default_rng(seed)
    m = sp.random(
        n, n, density=density, random_state=rng, data_rvs=lambda k: rng.uniform(0.1, 5.0, k)
    ).tocsr()
    m.setdiag(0)
    m.eliminate_zeros()
    return m


@given(st.integers(0, 10_000), st.integers(1, 60), st.sampled_from([0.02, 0.1, 0.3]))
def test_dijkstra_matches_scipy(seed, n, density):
    m = random_graph(seed, n, density)
    src = seed % n
    ref = dijkstra(m, directed=True, indices=src)
    ours = graph_dijkstra(m.indptr, m.indices, m.data, src)
    np.testing.assert_array_equal(np.isinf(ours), np.isinf(ref))
    np.testing.assert_allclose(ours[np.isfinite(ours)], ref[np.isfinite(ref)], rtol=1e-12)
    goal = (seed * 7 + 3) % n
    if np.isfinite(ref[goal]):
        res = graph_astar(m.indptr, m.indices, m.data, src, goal)
        assert res.cost == pytest.approx(ref[goal], rel=1e-12)
        assert res.path[0] == src and res.path[-1] == goal
        dense = m.toarray()
        assert np.all(dense[res.path[:-1], res.path[1:]] > 0), "path must follow edges"
        assert dense[res.path[:-1], res.path[1:]].sum() == pytest.approx(res.cost, rel=1e-12)
    else:
        with pytest.raises(NoPathError):
            graph_astar(m.indptr, m.indices, m.data, src, goal)


def test_astar_with_exact_heuristic_expands_less():
    m = random_graph(3, 300, 0.05)
    goal = 17
    h = dijkstra(m.T.tocsr(), directed=True, indices=goal)  # exact cost-to-go
    h[np.isinf(h)] = 0.0
    plain = graph_astar(m.indptr, m.indices, m.data, 0, goal)
    guided = graph_astar(m.indptr, m.indices, m.data, 0, goal, heuristic=h)
    assert guided.cost == pytest.approx(plain.cost, rel=1e-12)
    assert guided.expanded < plain.expanded


def test_graph_errors():
    ip, ix, w = np.array([0, 1, 1]), np.array([1]), np.array([1.0])
    with pytest.raises(ValueError, match="weights\\[0\\]"):
        graph_astar(ip, ix, np.array([-1.0]), 0, 1)
    with pytest.raises(ValueError, match="weights\\[0\\]"):
        graph_astar(ip, ix, np.array([np.nan]), 0, 1)
    with pytest.raises(ValueError, match="indices\\[0\\]"):
        graph_astar(ip, np.array([5]), w, 0, 1)
    with pytest.raises(ValueError, match="never decrease"):
        graph_astar(np.array([0, 2, 1]), np.array([1, 0]), np.array([1.0, 1.0]), 0, 1)
    with pytest.raises(ValueError, match="must be equal"):
        graph_astar(ip, ix, np.array([1.0, 2.0]), 0, 1)
    with pytest.raises(ValueError, match="goal 2"):
        graph_astar(ip, ix, w, 0, 2)
    with pytest.raises(TypeError, match="start"):
        graph_astar(ip, ix, w, 0.5, 1)
    with pytest.raises(ValueError, match="heuristic"):
        graph_astar(ip, ix, w, 0, 1, heuristic=np.array([1.0, -1.0]))
    with pytest.raises(NoPathError):
        graph_astar(ip, ix, w, 1, 0)
    assert graph_astar(ip, ix, w, 0, 1).path.tolist() == [0, 1]
