"""The smooth obstacle potential of Fig. 10.3 (thesis 10.2.4).

    c(d) = -d + eps/2               if d < 0
         = (d - eps)^2 / (2 eps)    if 0 <= d <= eps
         = 0                        otherwise

It is continuously differentiable: c(0) = eps/2 and c'(0) = -1 from both sides; c(eps) = c'(eps) = 0.
"""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["smooth_potential"]


def smooth_potential(d: Tensor, epsilon: float) -> tuple[Tensor, Tensor]:
    """Potential c(d) of Fig. 10.3 and its derivative dc/dd.

    Args:
        d: clearances (signed distance minus sphere radius), any shape.
        epsilon: the distance beyond which the potential vanishes, > 0.

    Returns:
        ``(c, dc)``, both shaped like ``d``. ``c`` is differentiable by autograd.
    """
    if not epsilon > 0:
        raise ValueError(f"epsilon must be positive, got {epsilon}")
    inside = -d + 0.5 * epsilon
    near = (d - epsilon) ** 2 / (2.0 * epsilon)
    zero = torch.zeros_like(d)
    c = torch.where(d < 0, inside, torch.where(d <= epsilon, near, zero))
    dc = torch.where(d < 0, -torch.ones_like(d), torch.where(d <= epsilon, (d - epsilon) / epsilon, zero))
    return c, dc
