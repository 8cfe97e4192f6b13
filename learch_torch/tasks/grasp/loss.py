"""The permutation-invariant fingertip loss of thesis Eq. 6.3."""

from __future__ import annotations

import itertools

import torch
from torch import Tensor

__all__ = ["PERMUTATIONS", "fingertip_loss"]

PERMUTATIONS = tuple(itertools.permutations(range(3)))  # the 6 permutations of the three fingers


def fingertip_loss(demo: Tensor, tips: Tensor) -> Tensor:
    """Eq. 6.3: ``L(y, y') = min_pi sum_i |p_i - p'_pi(i)|`` over the 6 permutations pi of the fingers.

    Args:
        demo: (3, 3) fingertip points p_i of the demonstrated configuration (finger, xyz).
        tips: (C, 3, 3) fingertip points p'_j of each hypothesised configuration.

    Returns:
        (C,) losses in the points' units (0 where a configuration has the demonstrated fingertips in any order).
    """
    if demo.shape != (3, 3) or tips.ndim != 3 or tips.shape[1:] != (3, 3):
        raise ValueError(
            f"need demo (3, 3) and tips (C, 3, 3), got {tuple(demo.shape)} and {tuple(tips.shape)}"
        )
    dist = (demo[None, :, None, :] - tips[:, None, :, :]).norm(dim=-1)  # (C, 3 demo, 3 hypothesis)
    perms = torch.tensor(PERMUTATIONS, device=tips.device)  # (6, 3)
    rows = torch.arange(3, device=tips.device)
    sums = dist[:, rows[None, :], perms].sum(-1)  # (C, 6)
    return sums.min(dim=1).values
