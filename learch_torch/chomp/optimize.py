"""CHOMP: covariant gradient descent, its Hamiltonian Monte Carlo variant, and Euclidean descent (10.2, 10.3).

All B problems of a batch are optimised together: every step is a tensor operation over ``(B, n, m)``.

- ``covariant``: ``xi <- xi - (1/lambda) A^-1 g`` (10.2.1), then the smooth joint-limit projection (Alg. 17).
- ``hmc``: annealed Hamiltonian Monte Carlo with kinetic energy ``1/2 u^T A u`` (10.2.3), velocities drawn
  from ``N(0, T_k A^-1)`` every ``resample_every`` leapfrog steps with ``T_k = T_0 anneal^k``, and a restart
  from the initial trajectory every ``restart_every`` iterations for the problems that have not yet been
  collision-free (10.3.2). The rejection step is skipped, as the thesis does.
- ``euclidean``: the same descent with A replaced by ``||A||_2 I`` (the smallest isotropic metric that bounds
  the prior, so the step is as stable as the covariant one; the A = I baseline of 10.3.2); joint limits by clamping.

One iteration is one gradient evaluation.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import torch
from torch import Tensor, nn

from learch_torch.chomp.hmc import drift, kick
from learch_torch.chomp.limits import smooth_project
from learch_torch.chomp.objective import ChompObjective
from learch_torch.chomp.prior import Metric
from learch_torch.chomp.rng import counter_normal

__all__ = ["METHODS", "ChompConfig", "ChompResult", "Chomp", "straight_line", "covariant_step"]

METHODS = ("covariant", "hmc", "euclidean")


@dataclass(frozen=True)
class ChompConfig:
    """Settings of the optimiser.

    Attributes:
        method: ``"covariant"``, ``"hmc"`` or ``"euclidean"``.
        iterations: gradient evaluations (400 in the thesis's benchmark).
        step: 1/lambda of Eq. 10.4.
        solver: how ``A^-1 g`` is solved (:meth:`learch_torch.chomp.prior.Metric.solve`).
        projection_iterations: passes of Algorithm 17 per step.
        leapfrog_step: HMC step e (default ``sqrt(2 step)``: at rest a leapfrog step moves like a descent step).
        temperature: HMC initial temperature T_0.
        anneal: HMC temperature factor per iteration.
        resample_every: HMC leapfrog steps between velocity draws.
        restart_every: HMC restart period in iterations (0: never).
        free_margin: clearance (m) the distance field must show at every free waypoint to call a trajectory
            collision-free during optimisation.
        keep_best: return the lowest-objective collision-free iterate (by the distance field and
            ``free_margin``) rather than the last one, when there is one. For HMC this is the best sample it
            drew; for descent, once converged, it is the last iterate.
    """

    method: str = "covariant"
    iterations: int = 400
    step: float = 0.01
    solver: str = "cholesky"
    projection_iterations: int = 10
    leapfrog_step: float | None = None
    temperature: float = 1.0
    anneal: float = 0.98
    resample_every: int = 5
    restart_every: int = 200
    free_margin: float = 0.01
    keep_best: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ValueError(f"iterations must be a non-negative integer, got {self.iterations}")
        if not self.step > 0:
            raise ValueError(f"step must be positive, got {self.step}")
        if self.leapfrog_step is not None and not self.leapfrog_step > 0:
            raise ValueError(f"leapfrog_step must be positive, got {self.leapfrog_step}")
        if not self.temperature >= 0 or not 0 < self.anneal <= 1:
            raise ValueError("temperature must be >= 0 and anneal in (0, 1]")
        if self.resample_every < 1 or self.restart_every < 0:
            raise ValueError("resample_every must be >= 1 and restart_every >= 0")


@dataclass
class ChompResult:
    """What :meth:`Chomp.plan` returns.

    Attributes:
        trajectory: ``(B, n+2, m)`` ends included.
        objective, prior, obstacle: ``(B,)`` at the returned trajectory.
        free: ``(B,)`` collision-free by the distance field at the waypoints.
        first_free: ``(B,)`` first iteration whose iterate was collision-free (-1: never).
        restarts: ``(B,)`` HMC restarts.
        history: ``(iterations + 1, B)`` tensors ``objective``, ``prior``, ``obstacle``, ``clearance``.
        seconds: wall time of the optimisation.
        cpu_seconds: CPU time this process spent in it (all threads; not inflated by other load).
    """

    trajectory: Tensor
    objective: Tensor
    prior: Tensor
    obstacle: Tensor
    free: Tensor
    first_free: Tensor
    restarts: Tensor
    history: dict[str, Tensor] = field(default_factory=dict)
    seconds: float = 0.0
    cpu_seconds: float = 0.0


def straight_line(start: Tensor, goal: Tensor, waypoints: int) -> Tensor:
    """The straight line in configuration space: ``(B, m), (B, m) -> (B, n, m)`` free waypoints."""
    t = torch.arange(1, waypoints + 1, dtype=start.dtype, device=start.device) / (waypoints + 1)
    return start.unsqueeze(1) + t.view(1, -1, 1) * (goal - start).unsqueeze(1)


def covariant_step(xi: Tensor, grad: Tensor, metric: Metric, step: float, solver: str = "cholesky") -> Tensor:
    """One update ``xi - step * M^-1 grad`` (Eq. 10.4's minimiser), ``(B, n, m)``."""
    return xi - step * metric.solve(grad, method=solver)


class Chomp(nn.Module):
    """The optimiser: an objective and settings.

    Args:
        objective: the CHOMP objective (robot, field, prior).
        config: settings.
    """

    def __init__(self, objective: ChompObjective, config: ChompConfig | None = None):
        super().__init__()
        self.objective = objective
        self.config = ChompConfig() if config is None else config
        prior_metric = objective.prior.metric
        if self.config.method == "euclidean":
            scale = float(torch.linalg.eigvalsh(prior_metric.A).max())
            self.metric = Metric.isotropic(prior_metric.n, scale)
        else:
            self.metric = prior_metric

    def _solve(self, g: Tensor) -> Tensor:
        return self.metric.solve(g, method=self.config.solver)

    def _project(self, xi: Tensor, lo: Tensor, hi: Tensor) -> Tensor:
        solve = None if self.config.method == "euclidean" else self._solve
        return smooth_project(xi, lo, hi, solve, self.config.projection_iterations)

    def plan(
        self, start: Tensor, goal: Tensor, init: Tensor | None = None, seeds: Tensor | None = None
    ) -> ChompResult:
        """Optimise B trajectories.

        Args:
            start, goal: ``(B, m)`` end configurations within the joint limits; their dtype and device are used.
            init: ``(B, n, m)`` initial free waypoints (default: the straight line).
            seeds: ``(B,)`` integer seeds of the HMC noise, one stream per problem (default ``0..B-1``).

        Returns:
            A :class:`ChompResult`.
        """
        obj, cfg = self.objective, self.config
        obj.check_problem(start, goal)
        B, m = start.shape
        n = obj.waypoints
        if init is None:
            init = straight_line(start, goal, n)
        elif init.shape != (B, n, m) or init.dtype != start.dtype:
            raise ValueError(
                f"init must be ({B}, {n}, {m}) of dtype {start.dtype}, got {tuple(init.shape)} {init.dtype}"
            )
        if seeds is None:
            seeds = torch.arange(B, device=start.device)
        elif seeds.shape != (B,):
            raise ValueError(f"seeds must have shape ({B},), got {tuple(seeds.shape)}")
        seeds = seeds.to(device=start.device, dtype=torch.int64)
        hmc = cfg.method == "hmc"
        eps = cfg.leapfrog_step if cfg.leapfrog_step is not None else math.sqrt(2.0 * cfg.step)
        lo, hi = obj.robot.limits(start)
        b = obj.prior.linear_term(start, goal)

        t0, c0 = time.perf_counter(), time.process_time()
        xi = self._project(init, lo, hi)
        xi0 = xi.clone()
        u = torch.zeros_like(xi)
        local = torch.zeros(B, dtype=torch.int64, device=start.device)  # iterations since the last restart
        ever_free = torch.zeros(B, dtype=torch.bool, device=start.device)
        first_free = torch.full((B,), -1, dtype=torch.int64, device=start.device)
        restarts = torch.zeros(B, dtype=torch.int64, device=start.device)
        inf = torch.full((B,), math.inf, dtype=start.dtype, device=start.device)
        best = {"xi": xi.clone(), "value": inf, "prior": inf.clone(), "obstacle": inf.clone()}
        hist = {k: [] for k in ("objective", "prior", "obstacle", "clearance")}
        for k in range(cfg.iterations + 1):
            if hmc and cfg.restart_every and 0 < k < cfg.iterations and k % cfg.restart_every == 0:
                again = ~ever_free
                xi = torch.where(again.view(B, 1, 1), xi0, xi)
                u = torch.where(again.view(B, 1, 1), torch.zeros_like(u), u)
                local = torch.where(again, torch.zeros_like(local), local)
                restarts = restarts + again.to(restarts.dtype)
            ev = obj.evaluate(xi, start, goal, b, need_grad=k < cfg.iterations)
            free = ev.clearance > cfg.free_margin
            for key, val in (("objective", ev.value), ("prior", ev.prior), ("obstacle", ev.obstacle)):
                hist[key].append(val)
            hist["clearance"].append(ev.clearance)
            first_free = torch.where(free & (first_free < 0), torch.full_like(first_free, k), first_free)
            ever_free = ever_free | free
            better = free & (ev.value < best["value"])
            best["xi"] = torch.where(better.view(B, 1, 1), xi, best["xi"])
            for key, val in (("value", ev.value), ("prior", ev.prior), ("obstacle", ev.obstacle)):
                best[key] = torch.where(better, val, best[key])
            if k == cfg.iterations:
                break
            if hmc:
                G = self._solve(ev.grad)  # (B, n, m) covariant gradient A^-1 g
                if k > 0:
                    u = kick(u, G, eps)  # the second half kick of the previous leapfrog step
                temp = cfg.temperature * cfg.anneal ** local.to(xi.dtype)
                z = counter_normal(seeds, k, (n, m), xi.dtype)
                fresh = torch.sqrt(temp).view(B, 1, 1) * self.metric.sample(z)
                draw = (local % cfg.resample_every) == 0
                u = torch.where(draw.view(B, 1, 1), fresh, u)
                u = kick(u, G, eps)
                xi = drift(xi, u, eps)
                local = local + 1
            else:
                xi = covariant_step(xi, ev.grad, self.metric, cfg.step, cfg.solver)
            xi = self._project(xi, lo, hi)
        if xi.is_cuda:
            torch.cuda.synchronize(xi.device)
        seconds, cpu_seconds = time.perf_counter() - t0, time.process_time() - c0

        use_best = ever_free if cfg.keep_best else torch.zeros_like(ever_free)
        xi_out = torch.where(use_best.view(B, 1, 1), best["xi"], xi)
        objective = torch.where(use_best, best["value"], ev.value)
        prior = torch.where(use_best, best["prior"], ev.prior)
        obstacle = torch.where(use_best, best["obstacle"], ev.obstacle)
        free_out = use_best | free
        trajectory = torch.cat([start.unsqueeze(1), xi_out, goal.unsqueeze(1)], dim=1)
        history = {key: torch.stack(v) for key, v in hist.items()}
        return ChompResult(
            trajectory,
            objective,
            prior,
            obstacle,
            free_out,
            first_free,
            restarts,
            history,
            seconds,
            cpu_seconds,
        )
