"""Smooth projection onto the joint limits (Algorithm 17, thesis 10.2.7).

While violations remain: take the update ``v`` of the L1 projection (clamping every joint to its limits),
smooth it by the inverse metric (``v <- A^-1 v``), and add it scaled so that the largest violation is
removed exactly. Joints are independent (A acts on each joint's waypoints), so each joint of each problem
gets its own scale. With ``solve=None`` (A = I) this is the plain clamp.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor

__all__ = ["smooth_project"]


def smooth_project(
    xi: Tensor,
    lower: Tensor,
    upper: Tensor,
    solve: Callable[[Tensor], Tensor] | None,
    max_iterations: int = 10,
) -> Tensor:
    """Remove joint-limit violations along smooth directions.

    Args:
        xi: ``(B, n, m)`` free waypoints.
        lower, upper: ``(m,)`` joint limits.
        solve: ``g -> A^-1 g`` for ``(B, n, m)`` tensors (None: no smoothing, the L1 projection).
        max_iterations: passes of the loop of Algorithm 17; a final clamp removes whatever is left (a no-op
            when the loop has converged, up to rounding).

    Returns:
        ``(B, n, m)`` waypoints within the limits.
    """
    if max_iterations < 0:
        raise ValueError(f"max_iterations must be >= 0, got {max_iterations}")
    lower, upper = lower.to(xi), upper.to(xi)
    if solve is not None:
        for _ in range(max_iterations):
            v = torch.minimum(torch.maximum(xi, lower), upper) - xi  # L1 projection update
            if not bool((v != 0).any()):
                break
            sv = solve(v)  # smoothed by A^-1
            idx = v.abs().argmax(dim=1, keepdim=True)  # (B, 1, m) largest violation per joint
            vmax, svmax = v.gather(1, idx), sv.gather(1, idx)
            ok = (vmax * svmax) > 0
            alpha = torch.where(
                ok, vmax / torch.where(ok, svmax, torch.ones_like(svmax)), torch.zeros_like(vmax)
            )
            step = alpha * sv
            # a joint whose smoothed update points the wrong way (never for the prior's metrics) is clamped
            step = torch.where(ok | (vmax == 0), step, v)
            xi = xi + step
    return torch.minimum(torch.maximum(xi, lower), upper)
