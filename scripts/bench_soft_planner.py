"""Benchmark the compiled soft (MaxEnt) planner against tabular MaxEnt IRL implementations, all measured here.

Task: the soft value and the expected state visitation counts (the MaxEnt gradient) from a corner start to
the opposite corner goal of a random cost grid (costs uniform in [2, 4), temperature 1, goal absorbing).
The peers are dense-matrix tabular methods, each run on the same gridworld written as its MDP:

* ``irl-maxent`` (``maxent.compute_expected_svf``, Ziebart 2008 Algorithm 1): a (S, S, A) transition table,
  2 S backward iterations of dense mat-vecs, forward pass to ``eps``.
* ``imitation`` (``mce_irl.mce_partition_fh`` + ``mce_occupancy_measures``): finite-horizon soft Bellman
  backups on a (S, A, S) table; the horizon is 4 (H + W) steps, the goal a zero-value self-loop and moves off
  the map go to a sink with a large negative reward.
* dense numpy value iteration (written here; the stand-in peer if a package is missing): log-space Jacobi
  soft backups on (A, S, S) one-hot matrices until the change is below tol, then the forward pass.

The grid is 4-connected so that every model is the same one: with state rewards r(s) = -costs[s] / T a path
earns -sum of its cells but the goal, and our geometric step cost (costs[u] + costs[v]) / 2 differs from it by
(costs[goal] - costs[start]) / 2 only, so the value shifts by a constant and the visitation counts agree (the
``max |dD|`` column). Ours is then also timed 8-connected and at 512^2. Each peer runs at the sizes it handles
within ``--peer-seconds``; a size it cannot reach is printed as skipped, not estimated silently.

The grid value solvers (``solver="active"``, the scaled linear system swept over an active set of blocks,
``"linear"``, the same swept over every cell, and ``"log"``, log-space sweeps) are timed side by side, with
their sweep counts (value + visits), the ratio to one A* call on a 1000^2 map (8-connected, costs uniform in
[1, 10), corner to corner: ``scripts/bench_planner.py``'s case) measured in the same run, and the largest relative difference of each solver's values, visits and gradients from the log
solver's (``--solvers-only``: that table alone).

    python scripts/bench_soft_planner.py [--quick] [--solvers-only] [--peer-seconds 120]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from learch_torch.experiments.common import median_time
from learch_torch.planning import astar
from learch_torch.planning.soft import NEIGHBOURS, SOLVERS, soft_plan

T = 1.0
TOL = 1e-8


def world(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(2.0, 4.0, (n, n))


def moves(n: int) -> np.ndarray:
    """(S, 4) next state of each 4-connected action, -1 off the map."""
    r, c = np.divmod(np.arange(n * n), n)
    out = np.full((n * n, 4), -1, dtype=np.int64)
    for a, (dr, dc) in enumerate(NEIGHBOURS[:4]):
        nr, nc = r + dr, c + dc
        ok = (nr >= 0) & (nr < n) & (nc >= 0) & (nc < n)
        out[ok, a] = nr[ok] * n + nc[ok]
    return out


def ours(costs: np.ndarray, connectivity: int = 4, solver: str = "log"):
    n = costs.shape[0]
    return soft_plan(
        costs, (0, 0), (n - 1, n - 1), temperature=T, connectivity=connectivity, tol=TOL, solver=solver
    )


def astar_seconds(n: int = 1000) -> float:
    """Median seconds of one 8-connected A* call corner to corner on an n^2 map of costs U[1, 10)."""
    costs = np.random.default_rng(0).uniform(1.0, 10.0, (n, n))
    return median_time(lambda: astar(costs, (0, 0), (n - 1, n - 1)), 5)[0]


def max_rel_diff(a, b) -> float:
    """Largest difference of a's value (elementwise), visits and gradient (relative to their largest entry)
    from b's."""
    fin = np.isfinite(b.value)
    dv = np.max(np.abs(a.value[fin] - b.value[fin]) / np.maximum(np.abs(b.value[fin]), 1e-300))
    dd = [
        np.max(np.abs(x - y)) / np.max(np.abs(y))
        for x, y in ((a.visits, b.visits), (a.cost_gradient, b.cost_gradient))
    ]
    return float(max(dv, *dd))


def solver_table(quick: bool) -> None:
    """Every solver at the larger sizes, against A* 1000^2 timed in this run."""
    t_astar = astar_seconds(300 if quick else 1000)
    size = "300^2" if quick else "1000^2"
    print(f"\none A* call, 8-conn {size} U[1, 10), corner to corner: {t_astar:.4f} s (median of 5)")
    print("solver  conn    size    seconds   sweeps(value+visits)   x A*   converged  max rel diff vs log")
    cases = [(64, 4), (64, 8), (128, 8)] if quick else [(256, 4), (256, 8), (512, 4), (512, 8), (1024, 8)]
    for n, conn in cases:
        costs = world(n, seed=1)
        plans, seconds = {}, {}
        for solver in SOLVERS:
            reps = 1 if quick or n >= 512 else 3
            seconds[solver], plans[solver] = median_time(
                lambda costs=costs, conn=conn, s=solver: ours(costs, conn, s), reps
            )
        for solver in SOLVERS:
            p, t = plans[solver], seconds[solver]
            sweeps = f"{p.field.iterations}+{p.visit_iterations}"
            diff = "" if solver == "log" else f"{max_rel_diff(p, plans['log']):.2e}"
            print(
                f"{solver:6s}  {conn}-conn  {n:4d}^2  {t:9.4f}  {sweeps:>20s}  {t / t_astar:6.1f}  {p.converged!s:9s}"
                f"  {diff}"
            )


# ------------------------------------------------------------------ peers


def irl_maxent_setup(costs: np.ndarray):
    from irl_maxent import maxent

    n = costs.shape[0]
    S, goal = n * n, n * n - 1
    nxt = moves(n)
    p = np.zeros((S, S, 4))
    for a in range(4):
        ok = (nxt[:, a] >= 0) & (np.arange(S) != goal)
        p[np.arange(S)[ok], nxt[ok, a], a] = 1.0
    p[goal, goal, 0] = 1.0  # absorbing goal whose partition value stays 1
    reward = -costs.ravel() / T
    reward[goal] = 0.0
    p0 = np.zeros(S)
    p0[0] = 1.0

    def run():
        return maxent.compute_expected_svf(p, p0, [goal], reward, eps=TOL)

    return run


def imitation_setup(costs: np.ndarray):
    from imitation.algorithms import mce_irl
    from seals.base_envs import TabularModelMDP

    n = costs.shape[0]
    S, goal, sink = n * n, n * n - 1, n * n
    nxt = moves(n)
    tm = np.zeros((S + 1, 4, S + 1))
    for a in range(4):
        to = np.where(nxt[:, a] >= 0, nxt[:, a], sink)
        tm[np.arange(S), a, to] = 1.0
    tm[goal, :, :] = 0.0
    tm[goal, :, goal] = 1.0  # every action stays: reward -log 4 keeps the goal's soft value at 0
    tm[sink, :, sink] = 1.0
    reward = np.append(-costs.ravel() / T, -1e4)
    reward[goal] = -np.log(4.0)
    p0 = np.zeros(S + 1)
    p0[0] = 1.0
    env = TabularModelMDP(transition_matrix=tm, reward_matrix=reward, horizon=8 * n, initial_state_dist=p0)

    def run():
        _, _, pi = mce_irl.mce_partition_fh(env)
        _, dcum = mce_irl.mce_occupancy_measures(env, pi=pi)
        return dcum[:S]

    return run


def dense_vi_setup(costs: np.ndarray):
    """Log-space Jacobi soft value iteration and forward pass on dense one-hot transition matrices."""
    n = costs.shape[0]
    S, goal = n * n, n * n - 1
    nxt = moves(n)
    c = costs.ravel()
    P = np.zeros((4, S, S))
    q = np.full((4, S), np.inf)
    for a in range(4):
        ok = (nxt[:, a] >= 0) & (np.arange(S) != goal)
        P[a, np.arange(S)[ok], nxt[ok, a]] = 1.0
        q[a, ok] = 0.5 * (c[ok] + c[nxt[ok, a]])
    d0 = np.zeros(S)
    d0[0] = 1.0

    def run():
        V = np.zeros(S)
        for _ in range(100_000):
            Q = q + P @ V  # (4, S): dense mat-vecs pick V(next)
            m = Q.min(axis=0)
            with np.errstate(invalid="ignore"):  # the goal has no actions: inf - inf, overwritten below
                Vn = m - T * np.log(np.exp(-(Q - m) / T).sum(axis=0))
            Vn[goal] = 0.0
            done = np.max(np.abs(Vn - V)) <= TOL
            V = Vn
            if done:
                break
        pi = np.exp(-(q + P @ V - V) / T)  # (4, S)
        pi[:, goal] = 0.0
        D = d0.copy()
        for _ in range(100_000):
            Dn = d0 + np.einsum("as,ast->t", pi * D, P)
            done = np.max(np.abs(Dn - D)) <= TOL
            D = Dn
            if done:
                break
        return D

    return run


PEERS = {"irl-maxent": irl_maxent_setup, "imitation": imitation_setup, "dense numpy VI": dense_vi_setup}
PEER_SIZES = {
    "irl-maxent": (8, 16, 24, 32, 48, 64),
    "imitation": (8, 16, 32, 48, 64),
    "dense numpy VI": (8, 16, 32, 48, 64),
}


def available(name: str) -> str | None:
    """None if the peer imports, else why not."""
    try:
        if name == "irl-maxent":
            import irl_maxent.maxent  # noqa: F401
        elif name == "imitation":
            import imitation.algorithms.mce_irl  # noqa: F401
            import seals.base_envs  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure means the peer cannot run here
        return f"{type(exc).__name__}: {exc}"
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="ours only, small sizes (a few seconds)")
    ap.add_argument("--solvers-only", action="store_true", help="only the table of solvers against A*")
    ap.add_argument(
        "--peer-seconds",
        type=float,
        default=120.0,
        help="stop growing a peer's size after a run slower than this (default 120)",
    )
    args = ap.parse_args()
    if args.solvers_only:
        solver_table(args.quick)
        return

    print(f"soft value + visitation, corner to corner, costs U[2, 4), T = {T}, tol = {TOL:g}; median seconds")
    sizes = (16, 64) if args.quick else (8, 16, 24, 32, 48, 64)
    for n in sizes:
        costs = world(n)
        reps = 5 if n <= 64 else 3
        t, plan = median_time(lambda costs=costs: ours(costs), reps)
        print(
            f"ours (4-conn)    {n:4d}^2  {t:10.5f} s  sweeps {plan.field.iterations}+{plan.visit_iterations}"
            f"  converged {plan.converged}"
        )
    big = (64, 128) if args.quick else (64, 256, 512)
    for n in big:
        for conn in (4, 8):
            costs = world(n, seed=1)
            reps = 1 if args.quick or n >= 512 else 3
            t, plan = median_time(lambda costs=costs, conn=conn: ours(costs, conn), reps)
            print(
                f"ours ({conn}-conn)    {n:4d}^2  {t:10.5f} s  sweeps {plan.field.iterations}+{plan.visit_iterations}"
                f"  converged {plan.converged}  visits[goal] {plan.visits[-1, -1]:.9f}"
            )
    solver_table(args.quick)
    if args.quick:
        return

    print("\npeer               size   peer s      ours s      peer/ours   max |dD| vs ours")
    for name, setup in PEERS.items():
        why = available(name)
        if why is not None:
            print(f"{name:16s}  not installed here ({why}); see the dense numpy VI stand-in")
            continue
        for n in PEER_SIZES[name]:
            costs = world(n)
            try:
                t0 = time.perf_counter()
                run = setup(costs)
                t_setup = time.perf_counter() - t0
                t, D = median_time(run, 3 if n <= 16 else 1)
            except MemoryError:
                print(f"{name:16s}  {n:4d}^2  out of memory")
                break
            # Ours again right after the peer, so that both see the same machine load.
            mine, plan = median_time(lambda costs=costs: ours(costs), 5)
            ref = plan.visits.ravel()
            dD = np.nanmax(np.abs(np.asarray(D)[:-1] - ref[:-1]))  # the goal's count differs by model
            print(
                f"{name:16s}  {n:4d}^2  {t:10.4f}  {mine:10.5f}  {t / mine:10.0f}x   {dD:.2e}"
                f"   (table setup {t_setup:.2f} s)"
            )
            if t > args.peer_seconds:
                bigger = [m for m in PEER_SIZES[name] if m > n]
                if bigger:
                    print(f"{name:16s}  sizes {bigger} skipped: {n}^2 took {t:.0f} s > --peer-seconds")
                break


if __name__ == "__main__":
    main()
