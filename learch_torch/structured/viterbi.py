"""Exact MAP inference on chains: Viterbi, its loss-augmented form and the best labelling other than the truth.

Every routine takes a padded batch: unary scores ``unary`` (N, L, K) (``u[i, j, k]``: part j of chain i labelled
k), a transition table ``trans`` (K, K) (``T[a, b]``: label a followed by b) and the (N, L) ``mask`` of the
chains' parts. The score of a labelling y of chain i is

    s_i(y) = sum_{j < L_i} u[i, j, y_j] + sum_{j < L_i - 1} T[y_j, y_{j+1}]

(the linear score w^T F_i mu of Eq. 7.1 written on the chain's parts). The loops run over positions only; the
labels of every chain are one tensor operation per position. Labels at padding are -1.
"""

from __future__ import annotations

import torch


def chain_score(
    unary: torch.Tensor, trans: torch.Tensor, mask: torch.Tensor, labels: torch.Tensor
) -> torch.Tensor:
    """(N,) scores s_i(y) of the labellings ``labels`` (N, L) (-1 or anything at padding)."""
    lab = torch.where(mask, labels, torch.zeros_like(labels))
    u = unary.gather(2, lab.unsqueeze(2)).squeeze(2)  # (N, L)
    total = (u * mask).sum(1)
    if lab.shape[1] > 1:
        pair = mask[:, 1:]  # (N, L - 1): the transition j -> j + 1 lies inside the chain
        t = trans[lab[:, :-1], lab[:, 1:]]
        total = total + (t * pair).sum(1)
    return total


def viterbi(
    unary: torch.Tensor, trans: torch.Tensor, mask: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """argmax_y s_i(y) of every chain (exact: max-sum dynamic programming, O(L K^2) per chain).

    Args:
        unary: (N, L, K) unary scores.
        trans: (K, K) transition scores.
        mask: (N, L) bool parts of each chain (a prefix, at least one part).

    Returns:
        labels (N, L) int64 (-1 at padding) and their (N,) scores.
    """
    n, length, k = unary.shape
    delta = unary[:, 0]  # (N, K): best score of a prefix ending in label k
    keep = torch.arange(k, device=unary.device).expand(n, k)
    back = []
    for j in range(1, length):
        best, arg = (delta.unsqueeze(2) + trans.unsqueeze(0)).max(1)  # over the previous label
        on = mask[:, j].unsqueeze(1)
        delta = torch.where(on, best + unary[:, j], delta)
        back.append(torch.where(on, arg, keep))  # padding passes the label through
    score, last = delta.max(1)
    labels = torch.empty(n, length, dtype=torch.int64, device=unary.device)
    labels[:, length - 1] = last
    for j in range(length - 1, 0, -1):
        labels[:, j - 1] = back[j - 1].gather(1, labels[:, j : j + 1]).squeeze(1)
    return torch.where(mask, labels, torch.full_like(labels, -1)), score


def hamming_augmented(
    unary: torch.Tensor, mask: torch.Tensor, y: torch.Tensor, scale: float = 1.0
) -> torch.Tensor:
    """(N, L, K) unary scores plus the Hamming loss ``scale * [k != y_j]`` of each part (the linear loss
    l_i^T mu of 7.1, one bit per part and label)."""
    wrong = torch.ones_like(unary)
    lab = torch.where(mask, y, torch.zeros_like(y))
    wrong.scatter_(2, lab.unsqueeze(2), 0.0)
    return unary + scale * wrong * mask.unsqueeze(2)


def loss_augmented_viterbi(
    unary: torch.Tensor, trans: torch.Tensor, mask: torch.Tensor, y: torch.Tensor, scale: float = 1.0
) -> tuple[torch.Tensor, torch.Tensor]:
    """argmax_y s_i(y) + scale * Hamming(y, y_i) of every chain: the inference of Algorithm 13 (line 2).

    Returns:
        labels (N, L) and their (N,) augmented scores s_i(y*) + scale * Hamming(y*, y_i).
    """
    return viterbi(hamming_augmented(unary, mask, y, scale), trans, mask)


def best_other(
    unary: torch.Tensor, trans: torch.Tensor, mask: torch.Tensor, y: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """argmax over y' != y_i of s_i(y'): the most offending wrong labelling (the unstructured margin of
    footnote 8), exact.

    A wrong labelling first departs from y_i at some part j with some label k != y_j; the best one doing so
    scores ``prefix(j - 1) + T[y_{j-1}, k] + u[j, k] + beta[j, k]``, with prefix the score of y_i's first j
    parts and beta[j, k] the best suffix after part j in label k (a backward Viterbi pass). The maximum over
    (j, k) is the answer; its suffix is read off the backward pointers.

    Returns:
        labels (N, L) and their (N,) scores (-inf where K = 1, no other labelling exists).
    """
    n, length, k = unary.shape
    dev = unary.device
    lab = torch.where(mask, y, torch.zeros_like(y))
    ninf = torch.tensor(float("-inf"), dtype=unary.dtype, device=dev)
    beta = torch.zeros(n, length, k, dtype=unary.dtype, device=dev)  # best suffix score after part j in k
    fwd = torch.zeros(n, length, k, dtype=torch.int64, device=dev)  # its next label
    for j in range(length - 2, -1, -1):
        nxt = unary[:, j + 1] + beta[:, j + 1]  # (N, K)
        best, arg = (trans.unsqueeze(0) + nxt.unsqueeze(1)).max(2)
        on = mask[:, j + 1].unsqueeze(1)
        beta[:, j] = torch.where(on, best, torch.zeros_like(best))
        fwd[:, j] = arg
    u_true = unary.gather(2, lab.unsqueeze(2)).squeeze(2) * mask  # (N, L)
    t_true = torch.zeros(n, length, dtype=unary.dtype, device=dev)  # T[y_{j-1}, y_j] at j >= 1
    if length > 1:
        t_true[:, 1:] = trans[lab[:, :-1], lab[:, 1:]] * mask[:, 1:]
    prefix = torch.cumsum(u_true + t_true, 1) - u_true - t_true  # score of the first j parts of y_i
    enter = torch.zeros(n, length, k, dtype=unary.dtype, device=dev)
    if length > 1:
        enter[:, 1:] = trans[lab[:, :-1]]  # (N, L - 1, K): T[y_{j-1}, k]
    cand = prefix.unsqueeze(2) + enter + unary + beta  # (N, L, K)
    cand = cand.masked_fill(torch.nn.functional.one_hot(lab, k).bool(), ninf)
    cand = cand.masked_fill(~mask.unsqueeze(2), ninf)
    score, flat = cand.reshape(n, -1).max(1)
    j0, k0 = flat // k, flat % k
    pos = torch.arange(length, device=dev).expand(n, length)
    labels = torch.where(pos < j0.unsqueeze(1), lab, torch.zeros_like(lab))
    labels[torch.arange(n, device=dev), j0] = k0
    for j in range(1, length):
        after = j > j0
        follow = fwd[:, j - 1].gather(1, labels[:, j - 1 : j]).squeeze(1)
        labels[:, j] = torch.where(after, follow, labels[:, j])
    return torch.where(mask, labels, torch.full_like(labels, -1)), score
