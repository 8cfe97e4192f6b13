"""Associative Markov networks (AMNs) and approximate MAP inference by alpha-expansion graph cuts (thesis 7.3, 7.4.2).

An AMN example is a graph of n nodes with node features ``x`` (n, d), undirected edges ``edges`` (m, 2) with
nonnegative edge features ``z`` (m, e) and true labels ``y`` (n,) in ``0..K-1``. The linear model w = (W, b, V)
scores a labelling by

    s(y) = sum_i (W[y_i] . x_i + b[y_i]) + sum_{(i, j)} [y_i = y_j] V[y_i] . z_ij            (Eq. 7.1)

with V >= 0 (associative: neighbours agreeing is rewarded, never penalised; the convex set W of 7.1). The
thesis's LADAR model (Anguelov et al. 2005) has one constant edge feature, z = 1, so V is one reward per class.

MAP inference argmax_y s(y) is NP-hard for K > 2; :func:`alpha_expansion` finds a labelling whose nonnegative
energy (:func:`nonneg_energy`) is within a factor 2 of the optimum (Boykov, Veksler & Zabih 2001), one max-flow
per expansion move (PyMaxflow, the Boykov-Kolmogorov solver). For K = 2 the energy is submodular and a single
graph cut is exact. By Theorem 7.3.2 the subgradient the approximate maximiser gives is a (1 - eta)-subgradient.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch


def _maxflow() -> Any:
    try:
        import maxflow
    except ImportError:
        raise ImportError(
            "alpha-expansion needs PyMaxflow: pip install -e '.[ladar]' (or pip install PyMaxflow)"
        ) from None
    return maxflow


@dataclass(frozen=True)
class AMNGraph:
    """One AMN example.

    Attributes:
        x: (n, d) float node features.
        edges: (m, 2) int64 undirected edges (i, j), i != j.
        z: (m, e) float nonnegative edge features.
        y: (n,) int64 true labels in ``0..K-1`` (-1 where unknown: only for prediction).
    """

    x: torch.Tensor
    edges: torch.Tensor
    z: torch.Tensor
    y: torch.Tensor

    def __post_init__(self) -> None:
        n, m = int(self.x.shape[0]), int(self.edges.shape[0])
        if self.x.ndim != 2 or self.y.shape != (n,) or self.edges.shape != (m, 2) or self.z.shape[:1] != (m,):
            raise ValueError(
                f"AMNGraph: x (n, d), edges (m, 2), z (m, e) and y (n,) disagree: {tuple(self.x.shape)}, "
                f"{tuple(self.edges.shape)}, {tuple(self.z.shape)}, {tuple(self.y.shape)}"
            )
        if self.z.ndim != 2 or (m and bool((self.z < 0).any())):
            raise ValueError("AMNGraph: edge features z must be a nonnegative (m, e) array (associativity)")
        if m and (
            int(self.edges.min()) < 0
            or int(self.edges.max()) >= n
            or bool((self.edges[:, 0] == self.edges[:, 1]).any())
        ):
            raise ValueError(f"AMNGraph: edges must join two different nodes in 0..{n - 1}")

    @property
    def nodes(self) -> int:
        """n, the number of nodes (B_i of Eq. 7.4: the labels predicted)."""
        return int(self.x.shape[0])


def make_graph(
    x: np.ndarray | torch.Tensor,
    edges: np.ndarray | torch.Tensor,
    y: np.ndarray | torch.Tensor | Sequence[int] | None = None,
    z: np.ndarray | torch.Tensor | None = None,
    dtype: torch.dtype = torch.float64,
) -> AMNGraph:
    """An :class:`AMNGraph` from arrays; ``z`` defaults to the constant edge feature 1 (7.4.2), ``y`` to -1."""
    xt = torch.as_tensor(np.asarray(x), dtype=dtype)
    et = torch.as_tensor(np.asarray(edges, dtype=np.int64).reshape(-1, 2))
    zt = torch.ones(len(et), 1, dtype=dtype) if z is None else torch.as_tensor(np.asarray(z), dtype=dtype)
    yt = (
        torch.full((len(xt),), -1, dtype=torch.int64)
        if y is None
        else torch.as_tensor(np.asarray(y, dtype=np.int64))
    )
    return AMNGraph(xt, et, zt, yt)


@dataclass
class AMNModel:
    """w = (W, b, V) of the AMN score s(y) (module docstring); ``flat()`` is the vector w of Eq. 7.4.

    Attributes:
        W: (K, d) node weights per label.
        b: (K,) label biases.
        V: (K, e) edge weights per label, >= 0.
    """

    W: torch.Tensor
    b: torch.Tensor
    V: torch.Tensor

    @classmethod
    def zeros(cls, labels: int, dim: int, edge_dim: int, dtype: torch.dtype = torch.float64) -> AMNModel:
        """w = 0, where the subgradient methods start."""
        return cls(
            torch.zeros(labels, dim, dtype=dtype),
            torch.zeros(labels, dtype=dtype),
            torch.zeros(labels, edge_dim, dtype=dtype),
        )

    @property
    def labels(self) -> int:
        """K."""
        return int(self.W.shape[0])

    def unary(self, g: AMNGraph) -> torch.Tensor:
        """(n, K) node scores W[k] . x_i + b[k]."""
        return g.x @ self.W.T + self.b

    def pairwise(self, g: AMNGraph) -> torch.Tensor:
        """(m, K) agreement rewards V[k] . z_ij (>= 0 when V >= 0)."""
        return g.z @ self.V.T

    def score(self, g: AMNGraph, labels: torch.Tensor) -> torch.Tensor:
        """s(labels), a 0-d tensor."""
        return amn_score(self.unary(g), self.pairwise(g), g.edges, labels)

    def predict(self, g: AMNGraph) -> torch.Tensor:
        """(n,) alpha-expansion labels approximately maximising s(y)."""
        return alpha_expansion(self.unary(g), self.pairwise(g), g.edges)

    def flat(self) -> torch.Tensor:
        """w as one vector [W.ravel(), b, V.ravel()]."""
        return torch.cat([self.W.reshape(-1), self.b, self.V.reshape(-1)])

    def with_flat(self, w: torch.Tensor) -> AMNModel:
        """The model of the vector ``w`` laid out as :meth:`flat`."""
        k, d = self.W.shape
        return AMNModel(w[: k * d].reshape(k, d), w[k * d : k * d + k], w[k * d + k :].reshape(k, -1))

    def project(self) -> AMNModel:
        """The model with V clamped to >= 0 (the Euclidean projection onto the associative set W)."""
        return AMNModel(self.W, self.b, self.V.clamp(min=0.0))

    def state_dict(self) -> dict[str, Any]:
        """The weights (CPU tensors), for checkpoints."""
        return {"W": self.W.detach().cpu(), "b": self.b.detach().cpu(), "V": self.V.detach().cpu()}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> AMNModel:
        """The model saved by :meth:`state_dict`.

        Raises:
            ValueError: the shapes do not form an AMN model.
        """
        W, b, V = (torch.as_tensor(state[key]) for key in ("W", "b", "V"))
        k = W.shape[0] if W.ndim == 2 else -1
        if W.ndim != 2 or b.shape != (k,) or V.ndim != 2 or V.shape[0] != k:
            raise ValueError(f"not an AMN model: W {tuple(W.shape)}, b {tuple(b.shape)}, V {tuple(V.shape)}")
        return cls(W, b, V)


def amn_score(
    unary: torch.Tensor, pair: torch.Tensor, edges: torch.Tensor, labels: torch.Tensor
) -> torch.Tensor:
    """s(y) = sum_i unary[i, y_i] + sum_e [y_i = y_j] pair[e, y_i] of (n,) labels (or (B, n) labellings -> (B,))."""
    lab = labels if labels.ndim == 2 else labels.unsqueeze(0)
    rows = torch.arange(lab.shape[1], device=lab.device).expand_as(lab)
    u = unary[rows, lab].sum(-1)
    li, lj = lab[:, edges[:, 0]], lab[:, edges[:, 1]]
    p = pair[torch.arange(len(edges), device=lab.device).expand_as(li), li] * (li == lj)
    s = u + p.sum(-1)
    return s if labels.ndim == 2 else s[0]


def nonneg_energy(
    unary: torch.Tensor, pair: torch.Tensor, edges: torch.Tensor, labels: torch.Tensor
) -> torch.Tensor:
    """The energy of a labelling in the nonnegative form of the factor-2 bound: E(y) = const - s(y) with

        E(y) = sum_i (max_k u_ik - u_i,y_i) + sum_e sum_k p_e^k [not (y_i = k and y_j = k)],

    every term >= 0 (p >= 0), a pairwise term that is P_e = sum_k p_e^k on every cut edge. Alpha-expansion's
    local optimum y^ satisfies E(y^) <= 2 E(y*) (the proof of Boykov, Veksler & Zabih, Theorem 6.1, goes through
    because a cut edge costs the maximal P_e)."""
    const = unary.max(1).values.sum() + pair.sum()
    return const - amn_score(unary, pair, edges, labels)


def _expansion_move(
    unary: np.ndarray, pair: np.ndarray, ei: np.ndarray, ej: np.ndarray, cur: np.ndarray, alpha: int
) -> np.ndarray:
    """One alpha-expansion move: the labelling among {keep cur_i, switch to alpha} of minimum energy -s(y),
    by one s-t min cut. Binary variable x_i = 1 means 'take alpha'; the pairwise table (A, B, C, D) =
    (E00, E01, E10, E11) of an edge is submodular (A + D <= B + C) because p >= 0."""
    mf = _maxflow()
    n = len(cur)
    rows = np.arange(n)
    e0 = -unary[rows, cur]  # E_i(0)
    e1 = -unary[:, alpha].copy()  # E_i(1)
    ci, cj = cur[ei], cur[ej]
    m = np.arange(len(ei))
    a = -pair[m, ci] * (ci == cj)
    b_ = -pair[m, ci] * (ci == alpha)
    c = -pair[m, cj] * (cj == alpha)
    d = -pair[:, alpha]
    # E = A + (C - A) x_i + (D - C) x_j + (B + C - A - D) (1 - x_i) x_j
    np.add.at(e1, ei, c - a)
    np.add.at(e1, ej, d - c)
    cap = np.maximum(b_ + c - a - d, 0.0)  # >= 0 up to rounding
    g = mf.Graph[float](n, len(ei))
    nodes = g.add_nodes(n)
    low = np.minimum(e0, e1)
    g.add_grid_tedges(nodes, e1 - low, e0 - low)  # sink side (x = 1) cuts the source edge: pays E_i(1)
    if len(ei):
        g.add_edges(ei, ej, cap, np.zeros_like(cap))
    g.maxflow()
    take = g.get_grid_segments(nodes)
    return np.where(take, alpha, cur)


def alpha_expansion(
    unary: torch.Tensor,
    pair: torch.Tensor,
    edges: torch.Tensor,
    cycles: int = 10,
    init: torch.Tensor | None = None,
) -> torch.Tensor:
    """Approximate argmax_y s(y) of an AMN by alpha-expansion (exact for K = 2: one graph cut on the binary,
    submodular energy).

    Args:
        unary: (n, K) node scores.
        pair: (m, K) agreement rewards, >= 0.
        edges: (m, 2) undirected edges.
        cycles: the most passes over the K labels (it stops at the first pass that changes nothing).
        init: (n,) start labelling; default the unary argmax.

    Returns:
        (n,) int64 labels, a local optimum under expansion moves (factor 2 of the optimum energy, see
        :func:`nonneg_energy`).

    Raises:
        ValueError: a pairwise reward is negative (the energy is not associative).
    """
    u = unary.detach().cpu().double().numpy()
    p = pair.detach().cpu().double().numpy()
    if p.size and p.min() < -1e-12:
        raise ValueError(
            f"alpha_expansion: agreement rewards must be >= 0 (associative), got min {p.min():.3g}"
        )
    p = np.maximum(p, 0.0)
    e = edges.cpu().numpy().astype(np.int64)
    ei, ej = e[:, 0], e[:, 1]
    k = u.shape[1]
    if k == 2:  # expanding 1 from all-0 is the full binary problem: exact
        cur = _expansion_move(u, p, ei, ej, np.zeros(len(u), dtype=np.int64), 1)
        return torch.as_tensor(cur, device=unary.device)
    cur = u.argmax(1) if init is None else init.cpu().numpy().astype(np.int64).copy()

    def energy(lab: np.ndarray) -> float:
        agree = lab[ei] == lab[ej]
        return float(-u[np.arange(len(lab)), lab].sum() - (p[np.arange(len(ei)), lab[ei]] * agree).sum())

    best = energy(cur)
    for _ in range(cycles):
        changed = False
        for alpha in range(k):
            cand = _expansion_move(u, p, ei, ej, cur, alpha)
            value = energy(cand)
            if value < best - 1e-12 * max(1.0, abs(best)):
                cur, best, changed = cand, value, True
        if not changed:
            break
    return torch.as_tensor(cur, device=unary.device)


def hamming_unary(unary: torch.Tensor, y: torch.Tensor, scale: float = 1.0) -> torch.Tensor:
    """(n, K) node scores plus the Hamming loss ``scale * [k != y_i]`` (the linear loss l_i^T mu of 7.1)."""
    wrong = torch.ones_like(unary)
    wrong.scatter_(1, y.clamp(min=0).unsqueeze(1), 0.0)
    return unary + scale * wrong


def loss_augmented(model: AMNModel, g: AMNGraph, scale: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """argmax_y s(y) + scale * Hamming(y, y_i) by alpha-expansion (Algorithm 13, line 2, approximate).

    Returns:
        (n,) labels y* and their augmented score s(y*) + scale * Hamming(y*, y_i) (0-d).
    """
    u = hamming_unary(model.unary(g), g.y, scale)
    pair = model.pairwise(g)
    lab = alpha_expansion(u, pair, g.edges)
    return lab, amn_score(u, pair, g.edges, lab)


def joint_features(g: AMNGraph, labels: torch.Tensor, k: int) -> AMNModel:
    """f(x, y) in the layout of :class:`AMNModel`: (sum_i onehot(y_i) x_i^T, sum_i onehot(y_i),
    sum_e [y_i = y_j] onehot(y_i) z_e^T); s(y) = w . f(x, y)."""
    oh = torch.nn.functional.one_hot(labels, k).to(g.x.dtype)  # (n, K)
    agree = (labels[g.edges[:, 0]] == labels[g.edges[:, 1]]).to(g.x.dtype).unsqueeze(1)
    oe = oh[g.edges[:, 0]] * agree  # (m, K)
    return AMNModel(oh.T @ g.x, oh.sum(0), oe.T @ g.z)


def amn_risk_and_subgradient(
    model: AMNModel, graphs: Sequence[AMNGraph]
) -> tuple[torch.Tensor, torch.Tensor]:
    """The structured hinge risks r_i(w) = (max_y [s_i(y) + H(y, y_i)] - s_i(y_i)) / B_i (Eq. 7.4, the max by
    alpha-expansion) and the sum over graphs of their subgradients (f_i(y*) - f_i(y_i)) / B_i (Algorithm 13).

    Returns:
        (N,) risks and the flat (P,) sum of subgradients (divide by N for the mean).
    """
    k = model.labels
    risks, total = [], torch.zeros_like(model.flat())
    for g in graphs:
        other, value = loss_augmented(model, g)
        size = float(g.nodes)
        risks.append((value - model.score(g, g.y)) / size)
        diff = joint_features(g, other, k).flat() - joint_features(g, g.y, k).flat()
        total = total + diff / size
    return torch.stack(risks) if risks else model.flat().new_zeros(0), total


def amn_objective(model: AMNModel, graphs: Sequence[AMNGraph], l2: float) -> float:
    """c(w) = (1/N) sum_i r_i(w) + (lambda / 2) |w|^2 (Eq. 7.4), the max by alpha-expansion."""
    r, _ = amn_risk_and_subgradient(model, graphs)
    return float(r.mean()) + 0.5 * l2 * float((model.flat() ** 2).sum())


def amn_accuracy(model: AMNModel, graphs: Sequence[AMNGraph]) -> float:
    """The fraction of nodes whose alpha-expansion label is the true one, over all ``graphs``."""
    right = sum(int((model.predict(g) == g.y).sum()) for g in graphs)
    return right / max(sum(g.nodes for g in graphs), 1)
