"""Reproduction (d), thesis 4.3.4 and Table 4.1: the L2 functional bundle method against projected Euclidean
functional gradient descent with fixed steps (0.005 to 0.1, log-spaced), on binary digit pairs.

Data: scikit-learn's ``digits`` (the thesis used MNIST) for the ten pairs of Table 4.1, features standardised,
a seeded stratified 2/3 : 1/3 split. Objective (Eq. 4.20, regularised least-squares classification):
F[f] = 1/2 sum_i (y_i - f(x_i))^2 + lambda/2 sum_i f(x_i)^2 with lambda = 0.1 (the thesis does not give it).
Approximators: networks with one hidden tanh unit, ``v tanh(u . x + c) + e``, each fitted by least squares with
25 L-BFGS iterations, and 25 outer iterations (both readings of "a single hidden node trained for 25
iterations").

- Fixed-step functional gradient descent (4.3.1): f <- f - step * h_t, h_t fitted to the functional gradient of
  Eq. 4.21, (f - y) + lambda f, at the training points.
- Functional bundle (4.3.2-4.3.3): cut t is the gradient of the risk, a_t = f_t - y, with b_t = R[f_t] - a_t . f_t;
  g_t is fitted to a_t; the dual QP on the simplex (Eq. 4.27-4.28) is solved to a primal-dual gap of 1e-9 and the
  hypothesis is sum_t gamma_t g_t.
- Function-value bundle (11.2): the same cuts, the unrestricted optimum f* = -A^T beta / lambda (Eq. 4.26), and
  one network with 16 hidden units fitted to f* (50 L-BFGS iterations) as the whole hypothesis.

    python scripts/repro_bundle_vs_fgd.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from learch_torch.core.learners.bundle import combination_coefficients
from learch_torch.core.qp import solve_simplex_qp
from learch_torch.experiments.common import markdown_table, pyplot, quick_parser, save, start
from learch_torch.experiments.kernel_vs_euclidean import digits_pair

PAIRS = ((3, 8), (4, 5), (2, 5), (3, 7), (4, 8), (5, 9), (0, 1), (1, 7), (2, 7), (3, 6))
STEPS = (0.005, 0.011, 0.022, 0.047, 0.1)
LAM = 0.1


class Net:
    """``sum_j v_j tanh(u_j . x + c_j) + e``, fitted by least squares with L-BFGS."""

    def __init__(self, dim: int, hidden: int, seed: int, lbfgs_iterations: int) -> None:
        g = torch.Generator().manual_seed(seed)
        self.u = (torch.randn(dim, hidden, generator=g, dtype=torch.float64) / np.sqrt(dim)).requires_grad_()
        self.c = torch.zeros(hidden, dtype=torch.float64, requires_grad=True)
        self.v = (0.1 * torch.randn(hidden, generator=g, dtype=torch.float64)).requires_grad_()
        self.e = torch.zeros((), dtype=torch.float64, requires_grad=True)
        self.iterations = lbfgs_iterations

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return torch.tanh(x @ self.u + self.c) @ self.v + self.e

    def fit(self, x: np.ndarray, t: np.ndarray) -> Net:
        xt, tt = torch.from_numpy(x), torch.from_numpy(t)
        opt = torch.optim.LBFGS(
            [self.u, self.c, self.v, self.e], max_iter=self.iterations, line_search_fn="strong_wolfe"
        )

        def closure():
            opt.zero_grad()
            loss = ((self(xt) - tt) ** 2).mean()
            loss.backward()
            return loss

        opt.step(closure)
        return self

    def values(self, x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self(torch.from_numpy(x)).numpy()


def objective(f: np.ndarray, y: np.ndarray) -> float:
    """Eq. 4.20 at the training values ``f``."""
    return float(0.5 * np.sum((y - f) ** 2) + 0.5 * LAM * np.sum(f * f))


def fixed_step(
    xtr: np.ndarray, ytr: np.ndarray, xte: np.ndarray, step: float, iterations: int, seed: int
) -> tuple[np.ndarray, list[float]]:
    """Fixed-step functional gradient descent (4.3.1): held-out values and the objective per iteration."""
    f, ft, trace = np.zeros(len(ytr)), np.zeros(xte.shape[0]), [objective(np.zeros(len(ytr)), ytr)]
    for t in range(iterations):
        grad = (f - ytr) + LAM * f  # Eq. 4.21
        h = Net(xtr.shape[1], 1, seed + t, 25).fit(xtr, grad)
        f, ft = f - step * h.values(xtr), ft - step * h.values(xte)
        trace.append(objective(f, ytr))
    return ft, trace


def bundle(
    xtr: np.ndarray,
    ytr: np.ndarray,
    xte: np.ndarray,
    iterations: int,
    seed: int,
    values_variant: bool = False,
) -> tuple[np.ndarray, list[float], float]:
    """The functional (or function-value) bundle: held-out values, objective per iteration, largest dual gap."""
    n = len(ytr)
    f, ft = np.zeros(n), np.zeros(xte.shape[0])
    cuts, offsets, g_tr, g_te, trace, gaps = [], [], [], [], [objective(f, ytr)], []
    for t in range(iterations):
        a = f - ytr  # gradient of the risk 1/2 ||y - f||^2 (the regulariser stays exact in the bundle)
        cuts.append(a)
        offsets.append(0.5 * np.sum((ytr - f) ** 2) - a @ f)
        am, b = np.asarray(cuts), np.asarray(offsets)
        if values_variant:
            sol = solve_simplex_qp(am @ am.T, b, LAM, tol=1e-9)
            f_star = -(am.T @ sol.beta) / LAM  # Eq. 4.26
            net = Net(xtr.shape[1], 16, seed + t, 50).fit(xtr, f_star)
            f, ft = net.values(xtr), net.values(xte)
        else:
            g = Net(xtr.shape[1], 1, seed + t, 25).fit(xtr, a)
            g_tr.append(g.values(xtr))
            g_te.append(g.values(xte))
            gm = np.asarray(g_tr)
            gamma, sol = combination_coefficients(gm @ am.T, gm @ gm.T, b, LAM, ridge=1e-10, tol=1e-9)
            f, ft = gm.T @ gamma, np.asarray(g_te).T @ gamma
        gaps.append(sol.gap)
        trace.append(objective(f, ytr))
    return ft, trace, max(gaps)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_bundle_vs_fgd.py``."""
    return quick_parser(__doc__, "outputs/repro/bundle_vs_fgd", threads="torch threads")


def run(a: argparse.Namespace) -> None:
    """Run both methods on the digit pairs; write ``results.json``, ``table.md`` and ``plot.png``."""
    out = start(a)
    pairs, iterations = (PAIRS[:1], 16) if a.quick else (PAIRS, 25)
    methods = ["bundle", "bundle, function values (11.2)"] + [f"step {s}" for s in STEPS]
    acc = {m: [] for m in methods}
    final_obj = {m: [] for m in methods}
    traces, max_gap = {}, 0.0
    for pa, pb in pairs:
        xtr, ytr, xte, yte = digits_pair(pa, pb)
        outs = {}
        ft, tr, gap = bundle(xtr, ytr, xte, iterations, seed=pa * 10 + pb)
        outs["bundle"], max_gap = (ft, tr), max(max_gap, gap)
        ft, tr, gap = bundle(xtr, ytr, xte, iterations, seed=pa * 10 + pb, values_variant=True)
        outs["bundle, function values (11.2)"], max_gap = (ft, tr), max(max_gap, gap)
        for s in STEPS:
            outs[f"step {s}"] = fixed_step(xtr, ytr, xte, s, iterations, seed=pa * 10 + pb)
        for m, (ft, tr) in outs.items():
            acc[m].append(float(np.mean(np.sign(ft) == yte)))
            final_obj[m].append(tr[-1])
            traces[(pa, pb, m)] = tr
    names = [f"{pa} vs {pb}" for pa, pb in pairs]
    table = "Held-out accuracy (thesis Table 4.1 layout):\n\n"
    table += markdown_table(
        ["method", *names, "mean"], [[m, *acc[m], float(np.mean(acc[m]))] for m in methods]
    )
    table += f"\nFinal training objective (Eq. 4.20) after {iterations} iterations:\n\n"
    table += markdown_table(["method", *names], [[m, *final_obj[m]] for m in methods])
    table += f"\nLargest primal-dual gap of any bundle dual solve: {max_gap:.2e}.\n"
    results = {
        "pairs": names,
        "accuracy": acc,
        "final_objective": final_obj,
        "max_gap": max_gap,
        "traces": {f"{k[0]} vs {k[1]}: {k[2]}": v for k, v in traces.items()},
    }
    save(out, "Functional bundle vs fixed-step functional gradient (4.3.4, Table 4.1)", results, table)

    show = pairs[:4]
    plt = pyplot()
    fig, ax = plt.subplots(1, len(show), figsize=(4.5 * len(show), 4), squeeze=False)
    cmap = plt.get_cmap("winter")
    for j, (pa, pb) in enumerate(show):
        for k, s in enumerate(STEPS):
            ax[0, j].plot(traces[(pa, pb, f"step {s}")], color=cmap(k / (len(STEPS) - 1)), label=f"step {s}")
        ax[0, j].plot(traces[(pa, pb, "bundle")], "r:", lw=2, label="bundle")
        ax[0, j].plot(traces[(pa, pb, "bundle, function values (11.2)")], "m--", label="bundle, values")
        ax[0, j].set(yscale="log", xlabel="iteration", ylabel="objective (Eq. 4.20)", title=f"{pa} vs {pb}")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=110)


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
