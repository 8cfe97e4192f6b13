"""The MMSC risks on chains and their subgradients (Eq. 7.4, Algorithm 13, footnote 8).

For chain i with B_i = L_i parts, true labels y_i and score s_i(y) = w^T f_i(y):

- ``structured`` (Eq. 7.4): r_i = (max_y [s_i(y) + H(y, y_i)] - s_i(y_i)) / B_i, H the Hamming loss;
  subgradient (f_i(y*) - f_i(y_i)) / B_i at the loss-augmented Viterbi labelling y* (Algorithm 13).
- ``perceptron`` (footnote 8): r_i = max_y s_i(y) - s_i(y_i) (no loss augmentation, no margin).
- ``unstructured`` (footnote 8, the margin of LeCun et al. 2007): r_i = max{0, 1 + max_{y != y_i} s_i(y) -
  s_i(y_i)}: a unit margin against the most offending wrong labelling, whatever its loss.
- ``independent``: a per-part multiclass hinge without transitions, r_i = sum_j max{0, 1 + max_{k != y_ij}
  u_jk - u_{j y_ij}} / B_i (each part classified alone; T gets no gradient and stays 0).

The regularised objective is c(w) = (1/N) sum_i r_i(w) + (lambda / 2) |w|^2 (Eq. 7.4).
"""

from __future__ import annotations

import torch

from learch_torch.structured.chain import ChainBatch
from learch_torch.structured.model import ChainModel
from learch_torch.structured.viterbi import best_other, chain_score, loss_augmented_viterbi, viterbi

RISKS = ("structured", "perceptron", "unstructured", "independent")


def feature_difference(
    batch: ChainBatch,
    labels: torch.Tensor,
    truth: torch.Tensor,
    weight: torch.Tensor,
    labels_count: int,
    transitions: bool = True,
) -> ChainModel:
    """sum_i [f_i(labels_i) - f_i(truth_i)], weighted per part: the subgradient of Algorithm 13 (line 3) in the
    layout of :class:`ChainModel`, with the joint feature map f_i(y) = sum_j [onehot(y_j) x_ij^T, onehot(y_j),
    onehot(y_{j-1}) onehot(y_j)^T].

    Args:
        batch: the chains.
        labels, truth: (N, L) labellings (anything at padding).
        weight: (N, L) weight of each part (padding is ignored); a transition j - 1 -> j has the weight of
            part j.
        labels_count: K.
        transitions: whether to count label transitions (False: T's part is 0).

    Returns:
        (W (K, d), b (K,), T (K, K)) of the weighted difference.
    """
    w = (weight * batch.mask).unsqueeze(2)
    k, dtype = labels_count, batch.x.dtype
    zero = torch.zeros_like(labels)
    hat = torch.nn.functional.one_hot(torch.where(batch.mask, labels, zero).clamp(min=0), k).to(dtype)
    ref = torch.nn.functional.one_hot(torch.where(batch.mask, truth, zero).clamp(min=0), k).to(dtype)
    diff = (hat - ref) * w  # (N, L, K)
    gW = torch.einsum("nlk,nld->kd", diff, batch.x)
    gb = diff.sum((0, 1))
    if transitions and labels.shape[1] > 1:
        prev = torch.cat([hat[:, :-1], ref[:, :-1]], 1)  # (N, 2 (L - 1), K)
        nxt = torch.cat([hat[:, 1:] * w[:, 1:], -ref[:, 1:] * w[:, 1:]], 1)
        gT = torch.einsum("nlk,nlm->km", prev, nxt)
    else:
        gT = torch.zeros(k, k, dtype=dtype, device=batch.x.device)
    return ChainModel(gW, gb, gT)


def risk_and_subgradient(model: ChainModel, batch: ChainBatch, risk: str) -> tuple[torch.Tensor, ChainModel]:
    """The risks r_i(w) of every chain and the sum over chains of their subgradients.

    Args:
        model: w.
        batch: N chains.
        risk: one of :data:`RISKS`.

    Returns:
        (N,) risks and sum_i g_i (a :class:`ChainModel` of gradients; divide by N for the mean).

    Raises:
        ValueError: unknown ``risk``.
    """
    r, other, truth, weight = unary_risk(model.unary(batch.x), model.T, batch, risk)
    return r, feature_difference(batch, other, truth, weight, model.labels, risk != "independent")


def unary_risk(
    unary: torch.Tensor, T: torch.Tensor, batch: ChainBatch, risk: str
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The risks r_i of chains whose scores are given per part and label, and what their subgradients are made of.

    The subgradient of r_i with respect to the unary score u_ijk is ``weight_ij ([other_ij = k] - [truth_ij =
    k])`` (Algorithm 13 in the unary coordinates; the impulses of the functional form,
    :mod:`~learch_torch.structured.functional`); with respect to T it is the weighted transition-count
    difference of :func:`feature_difference` (none for ``independent``).

    Args:
        unary: (N, L, K) scores u_ijk of label k at part j.
        T: (K, K) transition scores.
        batch: the N chains (features unused).
        risk: one of :data:`RISKS`.

    Returns:
        (N,) risks, (N, L) the competing labelling, (N, L) the labelling it is compared with (the truth, 0 at
        padding for ``independent``), (N, L) the weight of each part.

    Raises:
        ValueError: unknown ``risk``.
    """
    if risk not in RISKS:
        raise ValueError(f"risk must be one of {RISKS}, got {risk!r}")
    mask, y = batch.mask, batch.y
    size = batch.lengths.to(unary.dtype)  # B_i
    if risk == "independent":
        return _independent(unary, batch, size)
    true = chain_score(unary, T, mask, y)
    if risk == "structured":
        other, value = loss_augmented_viterbi(unary, T, mask, y)
        r = (value - true) / size
        weight = (1.0 / size).unsqueeze(1).expand_as(mask)
    elif risk == "perceptron":
        other, value = viterbi(unary, T, mask)
        r = value - true
        weight = torch.ones_like(mask, dtype=unary.dtype)
    else:
        other, value = best_other(unary, T, mask, y)
        margin = 1.0 + value - true
        r = margin.clamp(min=0.0)
        weight = (margin > 0).to(unary.dtype).unsqueeze(1).expand_as(mask)
    return r, other, y, weight


def _independent(
    unary: torch.Tensor, batch: ChainBatch, size: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The per-part multiclass hinge (no transitions) and what its subgradient is made of."""
    k, mask, y = unary.shape[2], batch.mask, batch.y
    lab = torch.where(mask, y, torch.zeros_like(y))
    u_true = unary.gather(2, lab.unsqueeze(2)).squeeze(2)  # (N, L)
    wrong = unary.masked_fill(torch.nn.functional.one_hot(lab, k).bool(), float("-inf"))
    u_other, other = wrong.max(2)
    margin = 1.0 + u_other - u_true
    active = (margin > 0) & mask
    r = (margin.clamp(min=0.0) * mask).sum(1) / size
    weight = active.to(unary.dtype) / size.unsqueeze(1)
    return r, other, lab, weight


def objective(model: ChainModel, batch: ChainBatch, risk: str, l2: float) -> float:
    """c(w) = (1/N) sum_i r_i(w) + (lambda / 2) |w|^2 (Eq. 7.4) on ``batch``."""
    r, _ = risk_and_subgradient(model, batch, risk)
    return float(r.mean()) + 0.5 * l2 * float((model.flat() ** 2).sum())
