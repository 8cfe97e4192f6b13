"""Footstep baselines a user tries before a learned cost: the nominal foothold, the best fixed offset and the
nearest training decision (docs/results/footstep_baselines.md).

Every decision's 961 candidates are the same body-frame offsets around the nominal target (candidate ``k`` is
offset ``k`` in every stance), so a baseline is one candidate index per decision.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from learch_torch.core.example import Example


def fixed_offset_index(train: Sequence[Example]) -> int:
    """The one candidate offset (relative to the nominal target) with the least mean task loss over the training
    decisions (ties: the lowest index)."""
    if not train:
        raise ValueError("the fixed-offset baseline needs at least one training decision")
    return int(np.argmin(np.mean(np.stack([np.asarray(ex.loss) for ex in train]), axis=0)))


def _flat(examples: Sequence[Example], mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    return torch.stack([((ex.features.double().cpu() - mean) / std).reshape(-1) for ex in examples])


def nearest_neighbour_indices(
    train: Sequence[Example], examples: Sequence[Example], chunk: int = 256
) -> np.ndarray:
    """Per decision of ``examples``, the demonstrated candidate index of the nearest training decision moving the
    same foot: nearest in Euclidean distance between the decisions' whole (961, d) feature blocks (every feature
    the learner sees, each column standardised by its mean and standard deviation over the training rows; a
    constant column is left unscaled). Ties go to the first training decision. A foot no training decision moves
    falls back to all training decisions."""
    if not train:
        raise ValueError("the nearest-neighbour baseline needs at least one training decision")
    rows = torch.cat([ex.features.double().cpu() for ex in train])
    mean, std = rows.mean(0), rows.std(0, unbiased=False)
    std = torch.where(std > 1e-12, std, torch.ones_like(std))
    ref = _flat(train, mean, std)
    ref_foot = np.array([int(ex.info["foot"]) for ex in train])
    ref_demo = np.array([int(ex.info["demo_index"]) for ex in train])
    out = np.empty(len(examples), dtype=np.int64)
    for lo in range(0, len(examples), chunk):
        part = examples[lo : lo + chunk]
        dist = torch.cdist(_flat(part, mean, std), ref).numpy()
        foot = np.array([int(ex.info["foot"]) for ex in part])
        same = foot[:, None] == ref_foot[None, :]
        same[~same.any(1)] = True
        out[lo : lo + len(part)] = ref_demo[np.argmin(np.where(same, dist, np.inf), axis=1)]
    return out


def pick_costs(index: int, num_candidates: int) -> np.ndarray:
    """Costs whose argmin is ``index``: 1 there, 2 elsewhere."""
    costs = np.full(num_candidates, 2.0)
    costs[index] = 1.0
    return costs


__all__ = ["fixed_offset_index", "nearest_neighbour_indices", "pick_costs"]
