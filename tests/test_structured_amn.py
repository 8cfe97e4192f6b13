"""AMN inference and learning against independent oracles: brute-force enumeration, finite differences, a QP."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from learch_torch.core.step_sizes import StepSize
from learch_torch.structured.amn import (
    AMNModel,
    alpha_expansion,
    amn_objective,
    amn_score,
    make_graph,
    nonneg_energy,
)
from learch_torch.structured.amn_fit import AMNFitSettings, amn_fit_steps, objective_and_subgradient

pytest.importorskip("maxflow", reason="PyMaxflow (the ladar extra) is not installed")


def _random_problem(seed: int, n: int, k: int):
    r = np.random.default_rng(seed)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n) if r.random() < 0.6]
    edges = torch.as_tensor(np.array(pairs, dtype=np.int64).reshape(-1, 2))
    unary = torch.as_tensor(r.normal(size=(n, k)))
    pair = torch.as_tensor(r.exponential(2.0, size=(len(edges), k)))
    init = torch.as_tensor(r.integers(0, k, n))
    return unary, pair, edges, init


def _all_labellings(n: int, k: int) -> torch.Tensor:
    return torch.tensor(list(itertools.product(range(k), repeat=n)), dtype=torch.int64)


@pytest.mark.parametrize("k", [2, 3])
def test_alpha_expansion_within_factor_two_of_brute_force(k: int) -> None:
    worse = 0
    for seed in range(60):
        n = 2 + seed % 5  # 2..6 nodes
        unary, pair, edges, init = _random_problem(seed, n, k)
        lab = alpha_expansion(unary, pair, edges, init=init)
        every = _all_labellings(n, k)
        best = nonneg_energy(unary, pair, edges, every).min()
        got = nonneg_energy(unary, pair, edges, lab)
        # the energy is const - score: the score gap equals the energy gap
        gap = amn_score(unary, pair, edges, every).max() - amn_score(unary, pair, edges, lab)
        assert float(gap) == pytest.approx(float(got - best), abs=1e-9)
        assert float(got) <= 2.0 * float(best) + 1e-9
        if k == 2:  # one graph cut on a binary submodular energy is exact
            assert float(got) == pytest.approx(float(best), abs=1e-9)
        worse += int(float(got) > float(best) + 1e-9)
    assert worse <= 10  # the local optimum is usually the global one on tiny graphs


def test_alpha_expansion_rejects_repulsive_edges() -> None:
    unary, pair, edges, _ = _random_problem(0, 4, 3)
    with pytest.raises(ValueError, match="must be >= 0"):
        alpha_expansion(unary, -pair - 1.0, edges)


def _toy_graph(seed: int, n: int = 30, k: int = 2, d: int = 4, scales: np.ndarray | None = None):
    from scipy.spatial import cKDTree

    r = np.random.default_rng(seed)
    pos = r.random((n, 2))
    y = np.clip((pos[:, 0] * k).astype(int), 0, k - 1)
    x = r.normal(size=(n, d))
    x[np.arange(n), y % d] += 0.8
    if scales is not None:
        x = x * scales
    _, nb = cKDTree(pos).query(pos, 4)
    edges = np.array([(i, j) for i in range(n) for j in nb[i, 1:] if i < j], dtype=np.int64)
    return make_graph(x, edges, y)


@pytest.mark.parametrize("k", [2, 3])
def test_subgradient_matches_finite_differences(k: int) -> None:
    graphs = [_toy_graph(s, n=12, k=k) for s in range(2)]
    r = np.random.default_rng(5)
    lam = 0.03
    base = AMNModel.zeros(k, 4, 1)
    w = torch.as_tensor(r.normal(size=base.flat().numel()))
    model = base.with_flat(w).project()
    w = model.flat()
    _, grad = objective_and_subgradient(model, graphs, lam)
    h = 1e-6
    for idx in range(w.numel()):
        if idx >= w.numel() - k and float(w[idx]) < 2 * h:  # V at its bound 0: one-sided, skip
            continue
        step = torch.zeros_like(w)
        step[idx] = h
        fd = (
            amn_objective(base.with_flat(w + step), graphs, lam)
            - amn_objective(base.with_flat(w - step), graphs, lam)
        ) / (2 * h)
        assert fd == pytest.approx(float(grad[idx]), abs=1e-6)


def test_relaxed_qp_equals_the_exact_objective_for_two_labels() -> None:
    pytest.importorskip("cvxpy", reason="cvxpy (the qp extra) is not installed")
    from learch_torch.structured.amn_qp import relaxed_qp

    graphs = [_toy_graph(s) for s in range(3)]
    model, value = relaxed_qp(graphs, 2, 0.01)
    # K = 2: the local-polytope LP is tight, so c_relaxed = c_exact at the QP's w
    assert amn_objective(model, graphs, 0.01) == pytest.approx(value, rel=1e-4)
    # and no iterate of the subgradient method gets below the optimum
    steps = list(amn_fit_steps(graphs, 2, AMNFitSettings("subgradient", StepSize("sqrt", 2.0), 0.01), 60))
    assert min(s.objective for s in steps) >= value - 1e-4
    assert min(s.objective for s in steps) <= value * 1.05


def test_fit_settings_reject_bad_values() -> None:
    with pytest.raises(ValueError, match="method must be one of"):
        AMNFitSettings("sgd")
    with pytest.raises(ValueError, match="eps must be > 0"):
        AMNFitSettings("newton", eps=0.0)


def test_newton_step_reaches_the_qp_objective_in_fewer_iterations() -> None:
    """Fig. 7.2's ordering on a tiny two-label problem with poorly scaled (unwhitened) features, where the
    QP's optimum is the exact optimum. Step sizes were chosen on other data seeds (100-102, 200-202): the
    Newton step alpha_t = 0.3 / sqrt(t), eps = 0.1; the subgradient method the thesis's 1 / (2 sqrt(t))."""
    pytest.importorskip("cvxpy", reason="cvxpy (the qp extra) is not installed")
    from learch_torch.structured.amn_qp import relaxed_qp

    scales = np.array([5.0, 1.0, 0.2, 0.05])
    graphs = [_toy_graph(s, scales=scales) for s in range(3)]
    lam, iterations, tol = 0.01, 120, 0.02  # "reached": best objective so far <= (1 + tol) QP optimum
    _, value = relaxed_qp(graphs, 2, lam)

    def first_hit(settings: AMNFitSettings) -> int:
        best = np.minimum.accumulate([s.objective for s in amn_fit_steps(graphs, 2, settings, iterations)])
        hit = np.nonzero(best <= (1 + tol) * value)[0]
        return int(hit[0]) if len(hit) else iterations + 1

    newton = first_hit(AMNFitSettings("newton", StepSize("sqrt", 0.3), lam, 0.1))
    sub = first_hit(AMNFitSettings("subgradient", StepSize("sqrt", 0.5), lam))
    assert newton <= iterations
    assert newton < sub
