"""The functional gradient of the MMP functional as a weighted regression data set (Eq. 6.2).

Features on the loss-augmented plan get +mu*, features on the demonstration get -mu; the regressor is fitted by
weighted least squares to targets sign(g) with weights |g| (the least-squares projection of 4.1.1).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from learch_torch.core.conv import block_map, grid_patches, pad_grid
from learch_torch.core.example import Example
from learch_torch.core.objective import NORMALIZATIONS
from learch_torch.planning.elements import Visitation


@dataclass(frozen=True)
class ImpulseSet:
    """A weighted regression data set of N impulses.

    Attributes:
        features: (N, d) feature vectors, or (N, C, r, r) patches of standardised bands around each impulse's
            cell when the regressor sees a receptive field r (:func:`build_impulses` with ``patch=r``).
        targets: (N,) +1 (raise the cost) or -1 (lower it).
        weights: (N,) > 0 impulse magnitudes |g|.
        example: (N,) int64 index of the example each impulse came from.
        element: (N,) int64 element index inside its example.
    """

    features: torch.Tensor
    targets: torch.Tensor
    weights: torch.Tensor
    example: np.ndarray
    element: np.ndarray

    def __len__(self) -> int:
        return int(self.targets.shape[0])

    @property
    def signed(self) -> torch.Tensor:
        """(N,) signed coefficients g = target * weight."""
        return self.targets * self.weights


def example_impulses(
    demo: Visitation,
    plan: Visitation,
    *,
    normalize: str = "none",
    score: np.ndarray | None = None,
    l2: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Net impulse coefficients of one example: ``g = mu* - mu`` per element (+ ``l2 * s`` of Eq. 4.21).

    Args:
        demo: demonstrated visitation mu_i.
        plan: loss-augmented optimal visitation mu*_i.
        normalize: ``"none"``; ``"path_length"`` divides by the demonstration's total visitation (long and short
            paths weigh the same per unit length); ``"example"`` scales the example's |g| to sum to 1 (each
            example counts equally however much its plan disagrees).
        score: (M,) current function values s(F_i), needed when ``l2 > 0``.
        l2: L2 functional regularisation constant lambda (Eq. 4.20-4.21): adds ``lambda * s(x)`` at every data
            point, pulling the function toward 0 where it is evaluated.

    Returns:
        (elements, g): the distinct element indices touched and their net coefficients (zeros dropped).
    """
    if normalize not in NORMALIZATIONS:
        raise ValueError(f"normalize must be one of {NORMALIZATIONS}, got {normalize!r}")
    idx = np.concatenate([plan.indices, demo.indices])
    coef = np.concatenate([plan.weights, -demo.weights])
    elements, inv = np.unique(idx, return_inverse=True)
    g: np.ndarray = np.bincount(inv, weights=coef, minlength=len(elements))
    if normalize == "path_length":
        g = g / max(demo.total, 1e-12)
    if l2 > 0:
        if score is None:
            raise ValueError("l2 regularisation needs the current scores")
        g = g + l2 * np.asarray(score, dtype=np.float64)[elements]
    if normalize == "example":
        total = np.abs(g).sum()
        g = g / total if total > 0 else g
    keep = g != 0
    return elements[keep], g[keep]


def build_impulses(
    examples: Sequence[Example],
    plans: Sequence[Visitation],
    *,
    normalize: str = "none",
    scores: Sequence[np.ndarray] | None = None,
    l2: float = 0.0,
    transform: Callable[[torch.Tensor], torch.Tensor] | None = None,
    patch: int = 0,
) -> ImpulseSet:
    """Collect the impulses of all examples into one :class:`ImpulseSet` (Eq. 6.2, summed over examples).

    Args:
        examples: the examples (their features F_i and demonstrations mu_i).
        plans: per example mu*_i, the visitation of the loss-augmented plan.
        normalize: see :func:`example_impulses`.
        scores: per example (M_i,) current function values, for ``l2``.
        l2: L2 functional regularisation constant.
        transform: a row-wise map (e.g. the model's standardisation) applied to the float32 features of the
            impulse rows only, so whole feature blocks are never transformed.
        patch: 0 for feature rows (N, d); an odd r > 0 for (N, d, r, r) patches of the transformed features
            viewed as a (d, H, W) map (every example needs its ``grid_shape``), border-replicated as
            :func:`~learch_torch.core.conv.pad_grid` pads the maps a convolutional term evaluates.
    """
    feats, coefs, ex_ids, elems = [], [], [], []
    padded: tuple[int, torch.Tensor] | None = (
        None  # the last example's padded map (examples of a block adjoin)
    )
    for i, (ex, plan) in enumerate(zip(examples, plans, strict=True)):
        e, g = example_impulses(
            ex.demo, plan, normalize=normalize, score=None if scores is None else scores[i], l2=l2
        )
        f = ex.features
        idx = torch.as_tensor(e, device=f.device)
        if patch:
            if ex.grid_shape is None:
                raise ValueError(
                    f"example {ex.name!r} has no grid shape: convolutional regressors (regressor=cnn) need "
                    "examples on an image grid (a task that sets Example.grid_shape, e.g. task=navigation)"
                )
            if padded is None or padded[0] != id(f):
                x = f.float() if transform is None else transform(f.float())
                padded = (id(f), pad_grid(block_map(x, ex.grid_shape), patch))
            feats.append(grid_patches(padded[1], ex.grid_shape[1], idx, patch))
        else:
            feats.append(f[idx])
        coefs.append(g)
        ex_ids.append(np.full(len(e), i, dtype=np.int64))
        elems.append(e)
    device = examples[0].features.device if len(examples) else torch.device("cpu")
    g = np.concatenate(coefs) if coefs else np.zeros(0)
    x = torch.cat(feats) if feats else torch.zeros(0, 0, device=device)
    if transform is not None and feats and not patch:
        x = transform(x.float())
    gt = torch.as_tensor(g, dtype=x.dtype, device=device)
    return ImpulseSet(
        features=x,
        targets=torch.sign(gt),
        weights=gt.abs(),
        example=np.concatenate(ex_ids) if ex_ids else np.zeros(0, np.int64),
        element=np.concatenate(elems) if elems else np.zeros(0, np.int64),
    )
