"""The hidden expert: a cost per candidate foothold that a teleoperator would roughly follow, and its walks.

Only the generator knows this cost; it makes the demonstrations and serves the metrics (regret, limits). Per
candidate v for swing foot k (all terms batched over decisions and candidates):

    cost = base
         + kin * |v - t|^2 / kin_scale^2                       stay near the kinematic default t
         + reach * relu(d_hip - reach_soft)^2 / 1 cm^2          leg stretch about the hip of the new stance
         + stability * exp(-r / radius_scale)                   support-triangle inscribed radius r
         + slope * min((g / slope_scale)^2, 10)                  terrain slope g under the foot
         + roughness * min((rho / rough_scale)^2, 4)             RMS residual of the local quadratic fit
         + height * ((z - z_stance) / height_scale)^2            stepping far up or down
         - crack * clip(kappa / concavity_scale, 0, 1) * exp(-relu(depth - gap_depth) / 5 mm)
         + gap * relu(depth - gap_depth) / 1 cm                  holes: a missing rock, a deep gap
         + hard * [d_hip > reach or r < min_radius or v off the map]

The crack term is the thesis's "preference for stable cracks in the terrain": a concave spot (kappa > 0) that is
not a deep gap is cheaper than the rock flanks around it. Demonstrations add small per-step noise: the target t
is jittered and each candidate's cost gets independent Gaussian noise.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np
import torch

from learch_torch.tasks.footstep.geometry import REACH, Robot, new_hip_distance, resulting_support
from learch_torch.tasks.footstep.maps import sample
from learch_torch.tasks.footstep.rollout import Rollout, rollout


@dataclass(frozen=True)
class ExpertParams:
    """Weights and scales of the hidden expert cost (see the module docstring), and its noise."""

    base: float = 1.5
    kin: float = 1.0
    kin_scale: float = 0.05
    reach: float = 0.5
    reach_soft: float = 0.095
    stability: float = 2.0
    radius_scale: float = 0.02
    min_radius: float = 0.02
    slope: float = 1.0
    slope_scale: float = 0.3
    roughness: float = 0.5
    rough_scale: float = 0.003
    height: float = 0.5
    height_scale: float = 0.06
    crack: float = 1.0
    concavity_scale: float = 50.0
    gap: float = 1.0
    gap_depth: float = 0.025
    hard: float = 20.0
    target_noise: float = 0.01
    cost_noise: float = 0.05

    @classmethod
    def from_dict(cls, doc: dict, where: str = "expert") -> ExpertParams:
        known = {f.name for f in fields(cls)}
        if not isinstance(doc, dict) or set(doc) - known:
            extra = sorted(set(doc) - known) if isinstance(doc, dict) else doc
            raise ValueError(f"{where}: unknown expert parameters {extra}; known: {sorted(known)}")
        return cls(**{k: float(v) for k, v in doc.items()})

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def expert_costs(
    robot: Robot,
    emaps: torch.Tensor,
    cell_size: float,
    stance: torch.Tensor,
    heading: torch.Tensor,
    foot: torch.Tensor,
    candidates: torch.Tensor,
    params: ExpertParams,
    target: torch.Tensor | None = None,
) -> torch.Tensor:
    """(N, M) noise-free hidden costs of candidates (N, M, 2), all > 0.

    Args:
        robot: the robot geometry.
        emaps: (5, H, W) :func:`~learch_torch.tasks.footstep.maps.expert_maps` of the board.
        cell_size: metres per cell.
        stance, heading, foot: (N, 4, 2), (N,), (N,) the decisions.
        candidates: (N, M, 2) hypothesised footholds.
        params: the expert.
        target: (N, 2) the aimed-at foothold (default: the nominal target, the square's centre).
    """
    p = params
    dt = emaps.dtype
    stance, heading, candidates = stance.to(dt), heading.to(dt), candidates.to(dt)
    if target is None:
        target = robot.nominal_target(stance, heading, foot)
    s, on = sample(emaps, candidates, cell_size)  # (N, M, 5)
    under, _ = sample(emaps[:1], stance, cell_size)
    z_stance = under[..., 0].mean(1)[:, None]
    d_hip = new_hip_distance(robot, stance, heading, foot, candidates)
    radius = resulting_support(stance, foot, candidates)
    depth = s[..., 4]
    cost = (
        p.base
        + p.kin * ((candidates - target[:, None, :]) ** 2).sum(-1) / p.kin_scale**2
        + p.reach * torch.relu(d_hip - p.reach_soft) ** 2 / 0.01**2
        + p.stability * torch.exp(-radius / p.radius_scale)
        + p.slope * torch.clamp((s[..., 1] / p.slope_scale) ** 2, max=10.0)
        + p.roughness * torch.clamp((s[..., 2] / p.rough_scale) ** 2, max=4.0)
        + p.height * ((s[..., 0] - z_stance) / p.height_scale) ** 2
        - p.crack
        * torch.clamp(s[..., 3] / p.concavity_scale, 0, 1)
        * torch.exp(-torch.relu(depth - p.gap_depth) / 0.005)
        + p.gap * torch.relu(depth - p.gap_depth) / 0.01
    )
    bad = (d_hip > REACH) | (radius < p.min_radius) | ~on
    return cost + p.hard * bad.to(dt)


def within_limits(
    robot: Robot,
    stance: torch.Tensor,
    heading: torch.Tensor,
    foot: torch.Tensor,
    footholds: torch.Tensor,
    params: ExpertParams,
) -> torch.Tensor:
    """(N,) whether each step keeps the expert's limits: reach about the hip <= 0.114 m and an inscribed radius
    of the resulting support triangle >= ``params.min_radius``."""
    hold = footholds[:, None, :]
    ok_reach = new_hip_distance(robot, stance, heading, foot, hold)[:, 0] <= REACH
    ok_support = resulting_support(stance, foot, hold)[:, 0] >= params.min_radius
    return ok_reach & ok_support


def expert_chooser(
    robot: Robot,
    emaps: torch.Tensor,
    cell_size: float,
    params: ExpertParams,
    rng: np.random.Generator | None = None,
):
    """A chooser for :func:`~learch_torch.tasks.footstep.rollout.rollout`: the expert's argmin, noisy with ``rng``."""

    def choose(stance, heading, foot, cand):
        target = robot.nominal_target(stance, heading, foot)
        if rng is not None:
            target = target + torch.as_tensor(
                rng.normal(0, params.target_noise, target.shape), dtype=target.dtype
            )
        cost = expert_costs(robot, emaps, cell_size, stance, heading, foot, cand, params, target)
        if rng is not None:
            cost = cost + torch.as_tensor(rng.normal(0, params.cost_noise, cost.shape), dtype=cost.dtype)
        return cost.argmin(-1)

    return choose


def walk_board(
    robot: Robot,
    emaps: torch.Tensor,
    cell_size: float,
    params: ExpertParams,
    rng: np.random.Generator,
    start: np.ndarray,
    heading: float,
    x_stop: float,
    max_steps: int = 400,
) -> Rollout:
    """The expert's noisy walk from a centroid ``start`` (2,) along ``heading`` until the body passes ``x_stop``.

    The first swing foot is the left-hind one; the stance starts in a steady crawl (``Robot.initial_stance``).
    """
    stance = robot.initial_stance(start, heading, 0)
    along = np.array([np.cos(heading), np.sin(heading)])
    steps = min(
        max_steps, int(np.ceil(max(0.0, (x_stop - start[0]) / max(along[0], 1e-3)) / (robot.stride / 4))) + 1
    )
    out = rollout(
        robot,
        expert_chooser(robot, emaps, cell_size, params, rng),
        stance[None],
        np.array([heading]),
        np.array([0]),
        steps,
    )
    centre = out.stances.mean(axis=2)[0]  # (K, 2)
    keep = int(np.argmax(centre[:, 0] >= x_stop)) if np.any(centre[:, 0] >= x_stop) else len(centre)
    return Rollout(
        out.stances[:, :keep], out.headings, out.feet[:, :keep], out.chosen[:, :keep], out.footholds[:, :keep]
    )
