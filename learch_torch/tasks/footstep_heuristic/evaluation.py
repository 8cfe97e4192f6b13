"""How a footstep heuristic is judged on held-out boards (thesis 6.6.2, Fig. 6.10): the footstep planner's node
expansions with the Euclidean heuristic over those with the learned one (the expansion ratio, > 1: the learned
heuristic is faster), and the learned plan's cost over the optimal plan's (the cost excess, %), uninflated
(weight 1) and in greedy best-first search, mean, median and worst over the queries.

The uninflated Euclidean plan is optimal (the Euclidean heuristic is admissible), so it is the demonstration
itself (:func:`~learch_torch.tasks.footstep_heuristic.demonstrate`); the Euclidean best-first plans are made
once per query and kept (:func:`euclidean_baselines`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from learch_torch.planning.footstep import BEST_FIRST_WEIGHT, euclidean_heuristic, plan_footsteps
from learch_torch.tasks.footstep_heuristic.learning import Demonstration

SETTINGS = {"uninflated": 1.0, "best_first": BEST_FIRST_WEIGHT}  # name -> the planner's weight


@dataclass(frozen=True)
class Baseline:
    """The Euclidean heuristic's plans of one query: (expansions, cost) per setting, and the optimal cost."""

    expanded: dict[str, int]
    cost: dict[str, float]
    optimal: float


def euclidean_baselines(demos: Sequence[Demonstration]) -> list[Baseline]:
    """Per demonstration (its lattice with its steps), the Euclidean heuristic's plans in every setting."""
    out = []
    for d in demos:
        q = d.query
        h = euclidean_heuristic(d.lattice, q.goal, q.radius)
        expanded, cost = {"uninflated": d.plan.expanded}, {"uninflated": d.plan.cost}
        for name, w in SETTINGS.items():
            if name != "uninflated":
                p = plan_footsteps(d.lattice, q.start, q.goal, radius=q.radius, heuristic=h, weight=w)
                expanded[name], cost[name] = p.expanded, p.cost
        out.append(Baseline(expanded, cost, d.plan.cost))
    return out


HeuristicOf = Callable[[Demonstration], np.ndarray]  # a demonstration -> (S,) heuristic over its lattice


def compare_with_euclidean(
    heuristic: HeuristicOf, demos: Sequence[Demonstration], baselines: Sequence[Baseline]
) -> dict[str, float]:
    """Expansion ratio (Euclidean / learned) and cost excess (100 (cost - optimal) / optimal) per setting.

    Args:
        heuristic: the learned heuristic of a demonstration's lattice and goal.
        demos: held-out demonstrations (lattices with their steps).
        baselines: :func:`euclidean_baselines` of ``demos``.

    Returns:
        ``SETTING/expansion_ratio_{mean,median,worst}`` (worst: the smallest ratio) and
        ``SETTING/cost_excess_pct_{mean,worst}`` (worst: the largest excess) for each of :data:`SETTINGS`
        (empty without demonstrations).
    """
    if not demos:
        return {}
    ratios: dict[str, list[float]] = {name: [] for name in SETTINGS}
    excess: dict[str, list[float]] = {name: [] for name in SETTINGS}
    for d, base in zip(demos, baselines, strict=True):
        q, h = d.query, heuristic(d)
        for name, w in SETTINGS.items():
            p = plan_footsteps(d.lattice, q.start, q.goal, radius=q.radius, heuristic=h, weight=w)
            ratios[name].append(base.expanded[name] / p.expanded)
            excess[name].append(100.0 * (p.cost - base.optimal) / base.optimal)
    out: dict[str, float] = {}
    for name in SETTINGS:
        r, e = np.array(ratios[name]), np.array(excess[name])
        out[f"{name}/expansion_ratio_mean"] = float(r.mean())
        out[f"{name}/expansion_ratio_median"] = float(np.median(r))
        out[f"{name}/expansion_ratio_worst"] = float(r.min())
        out[f"{name}/cost_excess_pct_mean"] = float(e.mean())
        out[f"{name}/cost_excess_pct_worst"] = float(e.max())
    return out


def rms_error(heuristic: Callable[[Demonstration], np.ndarray], demos: Sequence[Demonstration]) -> float:
    """The root-mean-square error of a heuristic against the true cost-to-go (thesis Fig. 8.1) over every state
    of the demonstrations' optimal plans: ``sqrt(mean((h(s) - R(s))^2))``, R the plan's remaining cost.

    Args:
        heuristic: the (S,) heuristic of a demonstration's lattice and goal.
        demos: demonstrations (their plans give the states and the true remaining costs).
    """
    errs = [heuristic(d)[d.plan.states] - d.remaining for d in demos]
    if not errs:
        return float("nan")
    e = np.concatenate(errs)
    return float(np.sqrt(np.mean(e**2)))
