"""Action and terrain features of candidate footholds (thesis 6.5.1, Fig. 6.5), batched over decisions.

For decision n (stance (4, 2), heading, swing foot k) and candidate v, in this column order:

* action: the distance and squared distance from v to each of the three supporting feet (taken in the crawl
  order after k: ``k+1, k+2, k+3``) and to k's original spot (8 columns); ``exp(-r / r_scale)`` with r the
  inscribed-circle radius of the support triangle that results (the new foothold and the two feet that stay
  down while foot k+1 swings); an indicator that k is a front foot;
* terrain: the Gaussian smoothings of the heights at v relative to the stance height (the mean smoothed height
  under the four feet), and per fit resolution the six quadratic-fit parameters at v: the offset a relative to
  the stance height, the gradient (b, c) and the curvatures (d, e, f) turned into the body frame, so that every
  feature is invariant to turning the world and the robot together;
* a constant 1.

All N x M rows come out as one (N * M, d) tensor in the maps' device: no loop over candidates or decisions.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from learch_torch.tasks.footstep.geometry import FRONT, resulting_support, rotation
from learch_torch.tasks.footstep.maps import sample


def feature_names(sigmas: Sequence[float], fit_radii: Sequence[float]) -> list[str]:
    """Column names of :func:`decision_features`."""
    names = [
        f"{kind}_{who}" for kind in ("dist", "dist2") for who in ("crawl1", "crawl2", "crawl3", "origin")
    ]
    names += ["exp_neg_radius", "front_foot"]
    names += [f"gauss_{s * 100:g}cm" for s in sigmas]
    for r in fit_radii:
        names += [
            f"quad{r * 100:g}cm_{p}" for p in ("a", "grad_fwd", "grad_left", "curv_ff", "curv_fl", "curv_ll")
        ]
    return names + ["const"]


def decision_features(
    maps: torch.Tensor,
    cell_size: float,
    num_sigmas: int,
    stance: torch.Tensor,
    heading: torch.Tensor,
    foot: torch.Tensor,
    candidates: torch.Tensor,
    radius_scale: float = 0.03,
) -> torch.Tensor:
    """(N * M, d) float32 features of every candidate of every decision on one board.

    Args:
        maps: (C, H, W) float32 channels of :func:`~learch_torch.tasks.footstep.maps.feature_maps`
            (``num_sigmas`` smoothings, then 6 per fit resolution), on the target device.
        cell_size: metres per cell.
        num_sigmas: how many leading channels are Gaussian smoothings.
        stance: (N, 4, 2) stances (map frame, metres).
        heading: (N,) headings (rad).
        foot: (N,) int64 swing feet.
        candidates: (N, M, 2) hypothesised footholds.
        radius_scale: r_scale of the ``exp(-r / r_scale)`` stability feature (m).
    """
    dev, dt = maps.device, maps.dtype
    stance, heading, candidates = stance.to(dev, dt), heading.to(dev, dt), candidates.to(dev, dt)
    foot = foot.to(dev)
    n, m, _ = candidates.shape
    ar = torch.arange(n, device=dev)
    order = torch.stack([(foot + j) % 4 for j in (1, 2, 3, 0)], 1)  # (N, 4): supporting feet, then the origin
    anchors = stance[ar[:, None], order]  # (N, 4, 2)
    dist = (candidates[:, :, None, :] - anchors[:, None, :, :]).norm(dim=-1)  # (N, M, 4)
    radius = resulting_support(stance, foot, candidates)  # (N, M)
    front = torch.as_tensor(FRONT, device=dev, dtype=dt)[foot]
    terrain, _ = sample(maps, candidates, cell_size)  # (N, M, C)
    under, _ = sample(maps[:1], stance, cell_size)  # (N, 4, 1): heights under the feet
    base = under[..., 0].mean(1)[:, None]  # (N, 1) stance height
    cols = [
        dist,
        dist * dist,
        torch.exp(-radius / radius_scale)[..., None],
        front[:, None, None].expand(n, m, 1),
        terrain[..., :num_sigmas] - base[..., None],
    ]
    rot = rotation(heading)[:, None]  # (N, 1, 2, 2)
    for j in range(num_sigmas, terrain.shape[-1], 6):
        a, b, c, d, e, f = terrain[..., j : j + 6].unbind(-1)
        grad = (torch.stack([b, c], -1)[..., None, :] @ rot)[..., 0, :]  # R^T g, as a row vector g^T R
        hess = torch.stack([torch.stack([2 * d, e], -1), torch.stack([e, 2 * f], -1)], -2)  # (N, M, 2, 2)
        hb = rot.transpose(-1, -2) @ hess @ rot
        cols.append(
            torch.stack(
                [a - base, grad[..., 0], grad[..., 1], hb[..., 0, 0] / 2, hb[..., 0, 1], hb[..., 1, 1] / 2],
                -1,
            )
        )
    cols.append(torch.ones(n, m, 1, device=dev, dtype=dt))
    return torch.cat(cols, -1).reshape(n * m, -1)
