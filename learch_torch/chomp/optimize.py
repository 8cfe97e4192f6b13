"""CHOMP: covariant gradient descent, its Hamiltonian Monte Carlo variant, and Euclidean descent (10.2, 10.3).

All B problems of a batch, and C chains of each, are optimised together: every step is a tensor operation over
``(B C, n, m)``.

- ``covariant``: ``xi <- xi - (1/lambda) A^-1 g`` (10.2.1), then the smooth joint-limit projection (Alg. 17).
- ``hmc``: annealed Hamiltonian Monte Carlo with kinetic energy ``1/2 u^T A u`` (10.2.3), velocities drawn
  from ``N(0, T_k A^-1)`` every ``resample_every`` leapfrog steps with ``T_k = T_0 anneal^k``. The rejection
  step is skipped, as the thesis does.
- ``euclidean``: the same descent with A replaced by ``||A||_2 I`` (the smallest isotropic metric that bounds
  the prior, so the step is as stable as the covariant one; the A = I baseline of 10.3.2); joint limits by clamping.

Restarts until success (10.3.2): a chain that has not been collision-free within ``restart_every`` iterations
of its last (re)start starts again from its problem's initial trajectory: HMC with fresh momentum and a reset
temperature, descent from the initial trajectory perturbed by smooth noise ``N(0, T_p A^-1)``. This goes on
past ``iterations`` until every problem has a collision-free chain or ``max_iterations`` are spent. Chains
1..C-1 of a problem start perturbed (descent) or with other momenta (HMC); the best collision-free chain is
returned. An optional ``verify`` callable (the planner passes its dense check) decides what collision-free
means at each restart boundary and at the end, so a trajectory the distance field calls free but the exact
geometry does not is restarted rather than returned.

One iteration is one gradient evaluation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import torch
from torch import Tensor, nn

from learch_torch.chomp.hmc import drift, kick
from learch_torch.chomp.limits import smooth_project
from learch_torch.chomp.objective import ChompObjective, WorkspaceCost
from learch_torch.chomp.prior import Metric
from learch_torch.chomp.rng import counter_normal

__all__ = ["METHODS", "ChompConfig", "ChompResult", "Chomp", "straight_line", "covariant_step"]

METHODS = ("covariant", "hmc", "euclidean")


@dataclass(frozen=True)
class ChompConfig:
    """Settings of the optimiser.

    Attributes:
        method: ``"covariant"``, ``"hmc"`` or ``"euclidean"``.
        iterations: gradient evaluations every problem gets (400 in the thesis's benchmark).
        max_iterations: total budget in iterations (None: ``iterations``). Past ``iterations`` the batch goes on
            only while some problem has no collision-free chain.
        chains: chains per problem, run side by side in the batch tensor (>= 1).
        step: 1/lambda of Eq. 10.4.
        solver: how ``A^-1 g`` is solved (:meth:`learch_torch.chomp.prior.Metric.solve`).
        projection_iterations: passes of Algorithm 17 per step.
        leapfrog_step: HMC step e (default ``sqrt(2 step)``: at rest a leapfrog step moves like a descent step).
        temperature: HMC initial temperature T_0.
        anneal: HMC temperature factor per iteration since the chain's last (re)start.
        resample_every: HMC leapfrog steps between velocity draws.
        restart_every: iterations a chain gets before it restarts while not collision-free (0: never).
        perturbation: temperature T_p of the smooth noise ``N(0, T_p A^-1)`` added to the initial trajectory
            when a descent chain (re)starts perturbed (about 0.5 sqrt(T_p) rad mid-trajectory for 40 waypoints).
        free_margin: clearance (m) the distance field must show at every free waypoint to call a trajectory
            collision-free during optimisation.
        keep_best: return the lowest-objective collision-free iterate (by the distance field and
            ``free_margin``) rather than the last one, when there is one. For HMC this is the best sample it
            drew; for descent, once converged, it is the last iterate.
    """

    method: str = "covariant"
    iterations: int = 400
    max_iterations: int | None = None
    chains: int = 1
    step: float = 0.01
    solver: str = "cholesky"
    projection_iterations: int = 10
    leapfrog_step: float | None = None
    temperature: float = 1.0
    anneal: float = 0.98
    resample_every: int = 5
    restart_every: int = 200
    perturbation: float = 0.5
    free_margin: float = 0.01
    keep_best: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ValueError(f"iterations must be a non-negative integer, got {self.iterations}")
        if self.max_iterations is not None and (
            int(self.max_iterations) != self.max_iterations or self.max_iterations < self.iterations
        ):
            raise ValueError(
                f"max_iterations must be an integer >= iterations ({self.iterations}), got {self.max_iterations}"
            )
        if int(self.chains) != self.chains or self.chains < 1:
            raise ValueError(f"chains must be a positive integer, got {self.chains}")
        if not self.step > 0:
            raise ValueError(f"step must be positive, got {self.step}")
        if self.leapfrog_step is not None and not self.leapfrog_step > 0:
            raise ValueError(f"leapfrog_step must be positive, got {self.leapfrog_step}")
        if not self.temperature >= 0 or not 0 < self.anneal <= 1:
            raise ValueError("temperature must be >= 0 and anneal in (0, 1]")
        if self.resample_every < 1 or self.restart_every < 0:
            raise ValueError("resample_every must be >= 1 and restart_every >= 0")
        if not self.perturbation >= 0:
            raise ValueError(f"perturbation must be >= 0, got {self.perturbation}")

    @property
    def budget(self) -> int:
        """Total iteration budget: ``max_iterations`` or, when None, ``iterations``."""
        return self.iterations if self.max_iterations is None else int(self.max_iterations)


@dataclass
class ChompResult:
    """What :meth:`Chomp.plan` returns: per problem, its best chain.

    Attributes:
        trajectory: ``(B, n+2, m)`` ends included.
        objective, prior, obstacle: ``(B,)`` at the returned trajectory.
        free: ``(B,)`` collision-free (by ``verify`` when given, else by the distance field at the waypoints).
        first_free: ``(B,)`` first iteration at which any chain of the problem was collision-free by the
            distance field (-1: never).
        restarts: ``(B,)`` restarts summed over the problem's chains.
        chain: ``(B,)`` index of the returned chain.
        chains: number of chains per problem.
        iterations: iterations the batch ran (at most the budget).
        history: ``(iterations + 1, B)`` tensors ``objective``, ``prior``, ``obstacle``, ``clearance`` of the
            returned chain.
        seconds: wall time of the optimisation.
        cpu_seconds: CPU time this process spent in it (all threads; not inflated by other load).
        rebased: ``(B,)`` whether ``restart_base`` replaced the problem's initial trajectory.
    """

    trajectory: Tensor
    objective: Tensor
    prior: Tensor
    obstacle: Tensor
    free: Tensor
    first_free: Tensor
    restarts: Tensor
    chain: Tensor | None = None
    chains: int = 1
    iterations: int = 0
    history: dict[str, Tensor] = field(default_factory=dict)
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    rebased: Tensor | None = None


def straight_line(start: Tensor, goal: Tensor, waypoints: int) -> Tensor:
    """The straight line in configuration space: ``(B, m), (B, m) -> (B, n, m)`` free waypoints."""
    t = torch.arange(1, waypoints + 1, dtype=start.dtype, device=start.device) / (waypoints + 1)
    return start.unsqueeze(1) + t.view(1, -1, 1) * (goal - start).unsqueeze(1)


def covariant_step(xi: Tensor, grad: Tensor, metric: Metric, step: float, solver: str = "cholesky") -> Tensor:
    """One update ``xi - step * M^-1 grad`` (Eq. 10.4's minimiser), ``(B, n, m)``."""
    return xi - step * metric.solve(grad, method=solver)


def _rows(mask: Tensor, new: Tensor, old: Tensor) -> Tensor:
    """``new`` where the ``(N,)`` mask holds, else ``old``, for ``(N, ...)`` tensors."""
    return torch.where(mask.view(-1, *([1] * (old.ndim - 1))), new, old)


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

    def _perturb(self, base: Tensor, seeds: Tensor, draw: Tensor) -> Tensor:
        """``base + sqrt(T_p) L^-T z``: smooth noise ``N(0, T_p A^-1)`` of the prior's metric, ``(N, n, m)``."""
        z = counter_normal(seeds, -1 - draw, tuple(base.shape[1:]), base.dtype)
        return base + math.sqrt(self.config.perturbation) * self.objective.prior.metric.sample(z)

    def plan(
        self,
        start: Tensor,
        goal: Tensor,
        init: Tensor | None = None,
        seeds: Tensor | None = None,
        verify: Callable[[Tensor], Tensor] | None = None,
        restart_base: Callable[[Tensor], tuple[Tensor, Tensor]] | None = None,
        extra: WorkspaceCost | None = None,
    ) -> ChompResult:
        """Optimise B problems with C chains each, restarting chains that stay in collision.

        Args:
            start, goal: ``(B, m)`` end configurations within the joint limits; their dtype and device are used.
            init: ``(B, n, m)`` initial free waypoints (default: the straight line).
            seeds: ``(B,)`` integer seeds, one noise stream per problem (default ``0..B-1``); chain c of a
                problem with seed s draws from stream ``s C + c``, so one chain reproduces the old streams.
            verify: ``(N, n+2, m) trajectories -> (N,) bool``, the test of collision-free used at restart
                boundaries and for the returned chains (default: the distance field with ``free_margin``).
            restart_base: ``(R,) problem indices -> ((R, n, m) new initial trajectories, (R,) bool found)``,
                called at a problem's first restart, and again at later ones until it returns ``found``; from
                then on the problem's (re)starts begin there (the planner passes a sampling-based initialiser,
                10.3.3, with a new seed at every call).
            extra: an optional extra workspace potential per problem (:class:`~learch_torch.chomp.objective.
                WorkspaceCost`, called with each chain's problem index), added to the objective; None (the
                default) leaves the optimisation exactly as without it.

        Returns:
            A :class:`ChompResult`.
        """
        obj, cfg = self.objective, self.config
        obj.check_problem(start, goal)
        B, m = start.shape
        n = obj.waypoints
        C = int(cfg.chains)
        dev = start.device
        if init is None:
            init = straight_line(start, goal, n)
        elif init.shape != (B, n, m) or init.dtype != start.dtype:
            raise ValueError(
                f"init must be ({B}, {n}, {m}) of dtype {start.dtype}, got {tuple(init.shape)} {init.dtype}"
            )
        if seeds is None:
            seeds = torch.arange(B, device=dev)
        elif seeds.shape != (B,):
            raise ValueError(f"seeds must have shape ({B},), got {tuple(seeds.shape)}")
        seeds = seeds.to(device=dev, dtype=torch.int64)
        hmc = cfg.method == "hmc"
        eps = cfg.leapfrog_step if cfg.leapfrog_step is not None else math.sqrt(2.0 * cfg.step)
        lo, hi = obj.robot.limits(start)

        # chain layout: row p * C + c is chain c of problem p. Chains of solved problems retire from the batch
        # once every problem has had ``iterations``: ``live`` holds the rows still optimised, ``st`` their state.
        N = B * C
        problem = torch.arange(B, device=dev).repeat_interleave(C)  # (N,)
        chain_id = torch.arange(C, device=dev).repeat(B)  # (N,)
        base = init.clone()  # (B, n, m) initial trajectory of each problem
        rebased = torch.zeros(B, dtype=torch.bool, device=dev)
        asked = torch.zeros(B, dtype=torch.bool, device=dev)
        t0, c0 = time.perf_counter(), time.process_time()
        zeros_b = torch.zeros(N, dtype=torch.bool, device=dev)
        inf = torch.full((N,), math.inf, dtype=start.dtype, device=dev)
        st = {
            "problem": problem,
            "chain_id": chain_id,
            "cseeds": seeds[problem] * C + chain_id,
            "s": start[problem],
            "g": goal[problem],
            "starts": torch.zeros(
                N, dtype=torch.int64, device=dev
            ),  # (re)starts so far: the perturbation's draw
            "local": torch.zeros(N, dtype=torch.int64, device=dev),  # iterations since the last (re)start
            "attempt_free": zeros_b.clone(),  # free since the last (re)start
            "done": zeros_b.clone(),  # verified collision-free: no more restarts
            "checked": zeros_b.clone(),  # this attempt's best went through ``verify``
            "first_free": torch.full((N,), -1, dtype=torch.int64, device=dev),
            "restarts": torch.zeros(N, dtype=torch.int64, device=dev),
        }
        st["b"] = obj.prior.linear_term(st["s"], st["g"])
        xi = base[problem]
        if not hmc and C > 1:  # descent chains other than the first start perturbed
            xi = _rows(chain_id > 0, self._perturb(xi, st["cseeds"], st["starts"]), xi)
        st["xi"] = self._project(xi, lo, hi)
        st["u"] = torch.zeros_like(st["xi"])
        for pre in ("best_", "safe_"):  # the best iterate, and the best one that passed ``verify``
            st[pre + "xi"] = st["xi"].clone()
            for key in ("value", "prior", "obstacle"):
                st[pre + key] = inf.clone()
        live = torch.arange(N, device=dev)
        fin: dict[str, Tensor] = {}
        hist: dict[str, list[Tensor]] = {k: [] for k in ("objective", "prior", "obstacle", "clearance")}
        budget = cfg.budget

        def retire(mask: Tensor) -> None:
            """Move the masked live chains' state into ``fin`` and out of the batch."""
            nonlocal live
            rows = live[mask]
            for key, val in st.items():
                if key not in fin:
                    fin[key] = torch.zeros((N, *val.shape[1:]), dtype=val.dtype, device=dev)
                fin[key][rows] = val[mask]
            keep = ~mask
            for key in list(st):
                st[key] = st[key][keep]
            live = live[keep]

        def accept(mask: Tensor, key: str = "best_xi") -> Tensor:
            """Verify the masked chains' iterates ``st[key]``; returns which passed."""
            if verify is None or not bool(mask.any()):
                return mask
            idx = torch.nonzero(mask).squeeze(1)
            q = torch.cat([st["s"][idx].unsqueeze(1), st[key][idx], st["g"][idx].unsqueeze(1)], dim=1)
            passed = torch.zeros_like(mask)
            passed[idx] = verify(q).to(device=dev, dtype=torch.bool)
            return passed

        def keep_safe(ok: Tensor) -> None:
            for key in ("xi", "value", "prior", "obstacle"):
                st["safe_" + key] = _rows(ok, st["best_" + key], st["safe_" + key])

        k = 0
        while True:
            # restart boundary: chains whose attempt is over and that are not yet known to be collision-free
            if cfg.restart_every and k < budget:
                at_boundary = (st["local"] >= cfg.restart_every) & ~st["done"]
            else:
                at_boundary = torch.zeros_like(st["done"])
            if bool(at_boundary.any()):
                ok = accept(at_boundary & st["attempt_free"])
                keep_safe(ok)
                st["done"] = st["done"] | ok
                again = at_boundary & ~ok
                if bool(again.any()):
                    need = torch.zeros(B, dtype=torch.bool, device=dev)
                    need[st["problem"][again]] = True
                    need = need & ~asked
                    if restart_base is not None and bool(need.any()):
                        idx = torch.nonzero(need).squeeze(1)
                        new, found = restart_base(idx)
                        found = found.to(device=dev, dtype=torch.bool)
                        base[idx] = torch.where(found.view(-1, 1, 1), new.to(base), base[idx])
                        rebased[idx] = found
                        need[idx] = found  # where none was found, ask again at the problem's next restart
                    asked = asked | need
                    p = st["problem"]
                    fresh = need[p] & rebased[p]  # the first start from a new base is unperturbed
                    restart_xi = base[p]
                    if not hmc:
                        perturbed = self._perturb(restart_xi, st["cseeds"], st["starts"] + 1)
                        restart_xi = _rows(fresh & (st["chain_id"] == 0), restart_xi, perturbed)
                    st["xi"] = _rows(again, self._project(restart_xi, lo, hi), st["xi"])
                    st["u"] = _rows(again, torch.zeros_like(st["u"]), st["u"])
                    st["local"] = torch.where(again, torch.zeros_like(st["local"]), st["local"])
                    st["starts"] = st["starts"] + again.to(torch.int64)
                    st["restarts"] = st["restarts"] + again.to(torch.int64)
                    st["attempt_free"] = st["attempt_free"] & ~again
                    st["checked"] = st["checked"] & ~again
                    for key in ("value", "prior", "obstacle"):  # a failed attempt leaves nothing to return
                        st["best_" + key] = torch.where(again, math.inf, st["best_" + key])

            if extra is None:
                ev = obj.evaluate(st["xi"], st["s"], st["g"], st["b"], need_grad=k < budget)
            else:
                ev = obj.evaluate(
                    st["xi"], st["s"], st["g"], st["b"], need_grad=k < budget, extra=extra, rows=st["problem"]
                )
            grad = ev.grad
            free = ev.clearance > cfg.free_margin
            st["ev_value"], st["ev_prior"], st["ev_obstacle"] = ev.value, ev.prior, ev.obstacle
            st["ev_clearance"], st["free"] = ev.clearance, free
            for key, val in (
                ("objective", ev.value),
                ("prior", ev.prior),
                ("obstacle", ev.obstacle),
                ("clearance", ev.clearance),
            ):
                row = hist[key][-1].clone() if hist[key] else torch.zeros(N, dtype=val.dtype, device=dev)
                row[live] = val  # retired chains keep their last value
                hist[key].append(row)
            ff = st["first_free"]
            st["first_free"] = torch.where(free & (ff < 0), torch.full_like(ff, k), ff)
            st["attempt_free"] = st["attempt_free"] | free
            better = free & (ev.value < st["best_value"])
            st["best_xi"] = _rows(better, st["xi"], st["best_xi"])
            for key, val in (("value", ev.value), ("prior", ev.prior), ("obstacle", ev.obstacle)):
                st["best_" + key] = torch.where(better, val, st["best_" + key])

            if k >= budget:
                break
            if k >= cfg.iterations:
                if cfg.restart_every:  # past the common budget a chain is done once its best passes the check
                    todo = st["attempt_free"] & ~st["done"] & ~st["checked"]
                    ok = accept(todo)
                    st["checked"] = st["checked"] | todo
                    keep_safe(ok)
                    st["done"] = st["done"] | ok
                    solved_chain = st["done"]
                else:
                    solved_chain = st["attempt_free"]
                solved = torch.zeros(B, dtype=torch.bool, device=dev)
                solved[st["problem"][solved_chain]] = True
                leaving = solved[st["problem"]]
                if bool(leaving.all()):
                    break
                if bool(leaving.any()):
                    retire(leaving)
                    grad = grad[~leaving]
            xi, u, local = st["xi"], st["u"], st["local"]
            if hmc:
                G = self._solve(grad)  # (N, n, m) covariant gradient A^-1 g
                u = _rows(local > 0, kick(u, G, eps), u)  # the second half kick of the previous leapfrog step
                temp = cfg.temperature * cfg.anneal ** local.to(xi.dtype)
                z = counter_normal(st["cseeds"], k, (n, m), xi.dtype)
                fresh_u = torch.sqrt(temp).view(-1, 1, 1) * self.metric.sample(z)
                draw = (local % cfg.resample_every) == 0
                u = _rows(draw, fresh_u, u)
                u = kick(u, G, eps)
                xi = drift(xi, u, eps)
            else:
                xi = covariant_step(xi, grad, self.metric, cfg.step, cfg.solver)
            st["xi"], st["u"], st["local"] = self._project(xi, lo, hi), u, local + 1
            k += 1
        retire(torch.ones(live.shape[0], dtype=torch.bool, device=dev))

        # the returned iterate of every chain, then the best chain of every problem
        use_best = fin["attempt_free"] if cfg.keep_best else torch.zeros_like(fin["attempt_free"])
        out = {
            key: _rows(use_best, fin["best_" + key], fin[("ev_" + key) if key != "xi" else "xi"])
            for key in ("xi", "value", "prior", "obstacle")
        }
        ok = use_best | fin["free"]
        if verify is not None:
            idx = torch.nonzero(ok).squeeze(1)
            passed = torch.zeros_like(ok)
            if idx.numel():
                q = torch.cat(
                    [start[problem[idx]].unsqueeze(1), out["xi"][idx], goal[problem[idx]].unsqueeze(1)], 1
                )
                passed[idx] = verify(q).to(device=dev, dtype=torch.bool)
            fall_back = ~passed & fin["done"]  # an earlier verified iterate beats a later unverified one
            for key in out:
                out[key] = _rows(fall_back, fin["safe_" + key], out[key])
            ok = passed | fin["done"]
        by_value = torch.where(ok, out["value"], inf).view(B, C).argmin(dim=1)
        by_clearance = fin["ev_clearance"].view(B, C).argmax(dim=1)  # none free: the chain nearest to it
        chosen = torch.where(ok.view(B, C).any(dim=1), by_value, by_clearance)  # (B,)
        rows = torch.arange(B, device=dev) * C + chosen
        if start.is_cuda:
            torch.cuda.synchronize(start.device)
        seconds, cpu_seconds = time.perf_counter() - t0, time.process_time() - c0

        ff = fin["first_free"].view(B, C)
        ff_any = torch.where(ff >= 0, ff, torch.full_like(ff, 1 << 62)).amin(dim=1)
        trajectory = torch.cat([start.unsqueeze(1), out["xi"][rows], goal.unsqueeze(1)], dim=1)
        history = {key: torch.stack(v)[:, rows] for key, v in hist.items()}
        restarts = fin["restarts"]
        return ChompResult(
            trajectory=trajectory,
            objective=out["value"][rows],
            prior=out["prior"][rows],
            obstacle=out["obstacle"][rows],
            free=ok[rows],
            first_free=torch.where(ff_any < (1 << 62), ff_any, torch.full_like(ff_any, -1)),
            restarts=restarts.view(B, C).sum(dim=1),
            chain=chosen,
            chains=C,
            iterations=k,
            history=history,
            seconds=seconds,
            cpu_seconds=cpu_seconds,
            rebased=rebased,
        )
