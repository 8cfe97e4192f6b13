"""The dual QP of the functional bundle method (thesis 4.3, Eq. 4.27-4.28): maximise
``b . beta - beta^T C beta / (2 lambda)`` over the probability simplex, solved to a stated primal-dual gap.

For any beta on the simplex the primal value of the induced hypothesis is ``max_t grad_t + beta^T C beta /
(2 lambda)`` with ``grad = b - C beta / lambda``, so the gap is ``max_t grad_t - beta . grad`` (the Frank-Wolfe
gap), zero exactly at the optimum. A pure numpy solver, independent of any learner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def project_simplex(v: np.ndarray) -> np.ndarray:
    """Euclidean projection of (T,) ``v`` onto the probability simplex (sort-based, O(T log T))."""
    u = np.sort(v)[::-1]
    css = np.cumsum(u) - 1.0
    k = np.arange(1, len(v) + 1)
    rho = int(np.nonzero(u - css / k > 0)[0][-1])
    return np.maximum(v - css[rho] / (rho + 1), 0.0)


@dataclass(frozen=True)
class DualSolution:
    """A solution of the bundle dual.

    Attributes:
        beta: (T,) dual weights on the simplex.
        dual: dual objective ``b . beta - beta^T C beta / (2 lambda)``.
        primal: primal value of the hypothesis the dual induces (upper bound on the bundle minimum).
        gap: ``primal - dual >= 0``.
        iterations: solver iterations.
    """

    beta: np.ndarray
    dual: float
    primal: float
    gap: float
    iterations: int


def _evaluate(c: np.ndarray, b: np.ndarray, lam: float, beta: np.ndarray) -> tuple[float, float, np.ndarray]:
    cb = c @ beta
    quad = float(beta @ cb) / (2 * lam)
    grad = b - cb / lam
    dual = float(b @ beta) - quad
    primal = float(grad.max()) + quad
    return dual, primal, grad


def solve_simplex_qp(
    c: np.ndarray, b: np.ndarray, lam: float, *, tol: float = 1e-10, max_iter: int = 20000
) -> DualSolution:
    """Maximise ``b . beta - beta^T C beta / (2 lambda)`` over the simplex (Eq. 4.27-4.28).

    A primal active-set method (exact on the working face, finite for strictly convex problems; C gets a
    Tikhonov term of 1e-13 of its mean diagonal, since bundles of nearly parallel cuts make it close to
    singular), followed if needed by accelerated projected gradient (FISTA with restarts), until the primal-dual
    gap, measured with the exact C, is at most ``tol * (1 + |dual|)``.

    Args:
        c: (T, T) symmetric positive semidefinite C.
        b: (T,) offsets.
        lam: lambda > 0.
        tol: relative primal-dual gap to reach.
        max_iter: iteration cap of each phase (the returned ``gap`` says how far it got).
    """
    c = np.asarray(c, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    t = b.shape[0]
    if c.shape != (t, t):
        raise ValueError(f"C must be ({t}, {t}), got {c.shape}")
    if not lam > 0:
        raise ValueError(f"lambda must be > 0, got {lam!r}")
    c = 0.5 * (c + c.T)
    beta = np.zeros(t)
    beta[int(np.argmax(b - np.diag(c) / (2 * lam)))] = 1.0  # best single cut
    beta, it = _active_set(c / lam, b, beta, max_iter)
    dual, primal, _ = _evaluate(c, b, lam, beta)
    if primal - dual <= tol * (1 + abs(dual)):
        return DualSolution(beta, dual, primal, max(primal - dual, 0.0), it)
    lipschitz = max(float(np.linalg.eigvalsh(c)[-1]) / lam, 1e-300)
    y, momentum, prev = beta.copy(), 1.0, dual
    for k in range(1, max_iter + 1):  # noqa: B007 - k counts the iterations reported below
        step = project_simplex(y + (b - c @ y / lam) / lipschitz)
        new_dual, new_primal, _ = _evaluate(c, b, lam, step)
        nxt = 0.5 * (1 + np.sqrt(1 + 4 * momentum**2))
        if new_dual < prev:  # restart the momentum when the dual went down
            y, momentum = step.copy(), 1.0
        else:
            y, momentum = step + ((momentum - 1) / nxt) * (step - beta), nxt
        prev = new_dual
        if new_primal - new_dual < primal - dual:
            beta, dual, primal = step, new_dual, new_primal
        if primal - dual <= tol * (1 + abs(dual)):
            break
    return DualSolution(beta, dual, primal, max(primal - dual, 0.0), it + k)


def _active_set(q: np.ndarray, b: np.ndarray, beta: np.ndarray, max_iter: int) -> tuple[np.ndarray, int]:
    """Minimise ``beta^T Q beta / 2 - b . beta`` over the simplex from the feasible ``beta``.

    The working set holds the bounds beta_i = 0 taken as active; on the free face the equality-constrained
    step solves ``[Q_FF 1; 1^T 0] [p; nu] = [-g_F; 0]``; a blocked step adds the blocking bound, a zero step
    drops the bound with the most negative multiplier ``g_i + nu``, and none negative means optimal.
    """
    t = len(b)
    q = q + 1e-13 * max(float(np.trace(q)) / max(t, 1), 1e-300) * np.eye(t)
    free = beta > 0
    beta = beta.copy()
    scale = 1.0 + float(np.abs(b).max(initial=0.0)) + float(np.abs(q).max(initial=0.0))
    at_face_minimum = False  # after a full step the iterate minimises the face; p is then rounding noise
    for it in range(1, max_iter + 1):
        f = np.nonzero(free)[0]
        g = q @ beta - b
        k = len(f)
        kkt = np.zeros((k + 1, k + 1))
        kkt[:k, :k] = q[np.ix_(f, f)]
        kkt[:k, k] = kkt[k, :k] = 1.0
        rhs = np.concatenate([-g[f], [0.0]])
        try:
            sol = np.linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
        p, nu = sol[:k], sol[k]
        if at_face_minimum or np.abs(p).max(initial=0.0) <= 1e-12:
            mu = g + nu
            mu[free] = 0.0
            j = int(np.argmin(mu))
            if mu[j] >= -1e-13 * scale:
                return beta, it
            free[j] = True
            at_face_minimum = False
            continue
        neg = p < 0
        ratios = np.where(neg, -beta[f] / np.where(neg, p, -1.0), np.inf)
        r = int(np.argmin(ratios))
        alpha = min(1.0, float(ratios[r]))
        beta[f] = beta[f] + alpha * p
        at_face_minimum = alpha >= 1.0
        if alpha < 1.0:
            beta[f[r]] = 0.0
            free[f[r]] = False
        beta = np.maximum(beta, 0.0)
        beta /= beta.sum()
    return beta, max_iter
