"""The relaxed AMN max-margin problem as one quadratic program (Taskar et al. 2004; the CPLEX baseline of 7.4.2).

The inner max of r_i (Eq. 7.4) over labellings is relaxed to the linear program over the local polytope

    max sum_{i,k} mu_ik (theta_ik + l_ik) + sum_{e,k} mu_ek theta_ek
    s.t. mu_ik >= 0, sum_k mu_ik = 1, mu_ek <= mu_ik, mu_ek <= mu_jk

(theta_ik = W[k] . x_i + b[k], theta_ek = V[k] . z_e >= 0, l the Hamming loss), which is exact for K = 2 and an
upper bound of the integer max for K > 2. Its dual,

    min sum_i zeta_i  s.t.  zeta_i >= theta_ik + l_ik + sum_{e at i} a_{e,i,k},  a_{e,i,k} + a_{e,j,k} >= theta_ek,
    a >= 0,

is linear in w, so c_relaxed(w) = (1/N) sum_i (sum_j zeta_ij - s_i(y_i)) / B_i + (lambda / 2) |w|^2 is minimised
jointly over (w, zeta, a) as one QP (cvxpy with its bundled solvers; the ``qp`` extra).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from learch_torch.structured.amn import AMNGraph, AMNModel, joint_features


def _cvxpy() -> Any:
    try:
        import cvxpy
    except ImportError:
        raise ImportError("the AMN QP needs cvxpy: pip install -e '.[qp]' (or pip install cvxpy)") from None
    return cvxpy


def _incidence(edges: np.ndarray, end: int, n: int) -> Any:
    """(n, m) sparse matrix with a 1 at (edges[e, end], e)."""
    import scipy.sparse as sp

    m = len(edges)
    return sp.csr_matrix((np.ones(m), (edges[:, end], np.arange(m))), shape=(n, m))


def relaxed_qp(
    graphs: Sequence[AMNGraph], labels: int, l2: float, solver: str | None = None
) -> tuple[AMNModel, float]:
    """Minimise the relaxed objective c_relaxed(w) over V >= 0 exactly.

    Args:
        graphs: N training graphs (a small subset: the QP has K (n + 2 m) variables per graph).
        labels: K.
        l2: lambda (> 0 keeps the problem strictly convex in w).
        solver: a cvxpy solver name (default: cvxpy's choice, Clarabel where installed).

    Returns:
        The minimising model and the optimal objective value.

    Raises:
        RuntimeError: the solver did not reach an optimal solution.
    """
    cp = _cvxpy()
    g0 = graphs[0]
    k, d, e = labels, g0.x.shape[1], g0.z.shape[1]
    W, b, V = cp.Variable((k, d)), cp.Variable(k), cp.Variable((k, e), nonneg=True)
    terms, cons = [], []
    for g in graphs:
        x, z = g.x.double().numpy(), g.z.double().numpy()
        ed, y = g.edges.numpy(), g.y.numpy()
        n, m = len(x), len(ed)
        loss = 1.0 - np.eye(k)[y]
        zeta = cp.Variable(n)
        theta = x @ W.T + np.ones((n, 1)) @ cp.reshape(b, (1, k), order="C") + loss
        if m:
            a0, a1 = cp.Variable((m, k), nonneg=True), cp.Variable((m, k), nonneg=True)
            theta = theta + _incidence(ed, 0, n) @ a0 + _incidence(ed, 1, n) @ a1
            cons.append(a0 + a1 >= z @ V.T)
        cons.append(zeta[:, None] @ np.ones((1, k)) >= theta)
        f = joint_features(g, g.y, k)
        true = cp.sum(cp.multiply(W, f.W.double().numpy())) + b @ f.b.double().numpy()
        true = true + cp.sum(cp.multiply(V, f.V.double().numpy()))
        terms.append((cp.sum(zeta) - true) / n)
    reg = 0.5 * l2 * (cp.sum_squares(W) + cp.sum_squares(b) + cp.sum_squares(V))
    problem = cp.Problem(cp.Minimize(sum(terms) / len(graphs) + reg), cons)
    problem.solve(solver=solver)
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"relaxed_qp: the solver ended with status {problem.status!r}")
    dt = g0.x.dtype
    model = AMNModel(*(torch.as_tensor(np.asarray(v.value), dtype=dt) for v in (W, b, V)))
    return model.project(), float(problem.value)
