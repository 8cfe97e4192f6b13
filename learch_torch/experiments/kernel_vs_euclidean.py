"""Reproduction (c), thesis 4.1.4 (Fig. 4.2, Algorithms 7 and 8): projected Euclidean functional gradient descent
against functional gradient descent in an RKHS, for kernel logistic regression.

Data: scikit-learn's ``digits`` (8x8 images, 64 features; the thesis used USPS, 16x16), pairs 2 vs 5, 3 vs 8 and
5 vs 9, features standardised on the training split, a seeded stratified 2/3 : 1/3 train/test split. RBF kernel
``exp(-||x - x'||^2 / (2 sigma^2))``; the thesis's sigma = 15 for 256 standardised USPS pixels scales to
sigma = 15 * sqrt(64 / 256) = 7.5 here (squared distances grow with the dimension), and sigma = 3.75 and 15 are
run too. lambda = 0.001 and the RLS constant gamma = 5 as the thesis. Both methods use an exact line search.

Objective (Eq. 4.10, in the usual sign convention): F(alpha) = sum_i log(1 + exp(-y_i f_i)) + lambda/2 alpha^T K
alpha with f = K alpha. Kernel gradient coefficients b_i = -y_i p(y != y_i | x_i) + lambda alpha_i; Algorithm 7
steps along -b, Algorithm 8 along -(K + gamma I)^{-1} b (the RLS projection of the Euclidean gradient).

    python scripts/repro_kernel_vs_euclidean.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import expit
from sklearn.datasets import load_digits
from sklearn.model_selection import train_test_split

from learch_torch.experiments.common import markdown_table, pyplot, quick_parser, save, start

PAIRS = ((2, 5), (3, 8), (5, 9))
LAM, GAMMA = 1e-3, 5.0


def digits_pair(a: int, b: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Standardised (x_train, y_train, x_test, y_test) for digits a (y = +1) vs b (y = -1)."""
    x, y = load_digits(return_X_y=True)
    keep = (y == a) | (y == b)
    x, y = x[keep].astype(np.float64), np.where(y[keep] == a, 1.0, -1.0)
    xtr, xte, ytr, yte = train_test_split(x, y, test_size=1 / 3, random_state=seed, stratify=y)
    mu, sd = xtr.mean(0), xtr.std(0)
    sd[sd < 1e-8] = 1.0
    return (xtr - mu) / sd, ytr, (xte - mu) / sd, yte


def rbf(x: np.ndarray, z: np.ndarray, sigma: float) -> np.ndarray:
    """The RBF kernel matrix between the rows of ``x`` and ``z``."""
    d2 = (x * x).sum(1)[:, None] + (z * z).sum(1)[None, :] - 2 * x @ z.T
    return np.exp(-np.maximum(d2, 0.0) / (2 * sigma**2))


def objective(k: np.ndarray, y: np.ndarray, alpha: np.ndarray) -> float:
    """Eq. 4.10 at the coefficients ``alpha``."""
    f = k @ alpha
    return float(np.sum(np.logaddexp(0.0, -y * f)) + 0.5 * LAM * alpha @ f)


def descend(k: np.ndarray, y: np.ndarray, iterations: int, euclidean: bool) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 7 (``euclidean=False``) or 8; returns alpha and (elapsed seconds, objective) per iteration."""
    t0 = time.perf_counter()
    n = len(y)
    pre = np.linalg.inv(k + GAMMA * np.eye(n)) if euclidean else None  # Algorithm 8 line 3, timed
    alpha = np.zeros(n)
    trace = [(time.perf_counter() - t0, objective(k, y, alpha))]
    for _ in range(iterations):
        f = k @ alpha
        b = -y * expit(-y * f) + LAM * alpha
        d = pre @ b if euclidean else b
        kd, ka = k @ d, f
        dkd, dka, aka = d @ kd, d @ ka, alpha @ ka

        def phi(eta, f=f, kd=kd, dkd=dkd, dka=dka, aka=aka):
            g = f - eta * kd
            return np.sum(np.logaddexp(0.0, -y * g)) + 0.5 * LAM * (aka - 2 * eta * dka + eta**2 * dkd)

        eta = minimize_scalar(phi, bracket=(0.0, 1.0), method="brent", options={"xtol": 1e-10}).x
        alpha = alpha - eta * d
        trace.append((time.perf_counter() - t0, objective(k, y, alpha)))
    return alpha, np.asarray(trace)


def accuracy(alpha: np.ndarray, xtr: np.ndarray, xte: np.ndarray, yte: np.ndarray, sigma: float) -> float:
    """Held-out accuracy of the kernel classifier ``alpha``."""
    return float(np.mean(np.sign(rbf(xte, xtr, sigma) @ alpha) == yte))


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_kernel_vs_euclidean.py``."""
    return quick_parser(__doc__, "outputs/repro/kernel_vs_euclidean", threads="BLAS threads")


def run(a: argparse.Namespace) -> None:
    """Run both methods on the pairs and kernel widths; write ``results.json``, ``table.md`` and ``plot.png``."""
    out = start(a)
    pairs, sigmas, iterations = (PAIRS[:1], (7.5,), 10) if a.quick else (PAIRS, (3.75, 7.5, 15.0), 300)
    results, rows, traces = {}, [], {}
    for pa, pb in pairs:
        xtr, ytr, xte, yte = digits_pair(pa, pb)
        for sigma in sigmas:
            k = rbf(xtr, xtr, sigma)
            runs = {}
            for name, euclid in (("RKHS (Alg. 7)", False), ("projected Euclidean (Alg. 8)", True)):
                alpha, trace = descend(k, ytr, iterations, euclid)
                runs[name] = (alpha, trace)
            best = min(r[1][:, 1].min() for r in runs.values())
            for name, (alpha, trace) in runs.items():
                target = best + 1e-3 * max(abs(best), 1.0)
                hit = np.nonzero(trace[:, 1] <= target)[0]
                t_hit = float(trace[hit[0], 0]) if len(hit) else float("nan")
                it_hit = int(hit[0]) if len(hit) else None
                acc = accuracy(alpha, xtr, xte, yte, sigma)
                key = f"{pa} vs {pb}, sigma {sigma}, {name}"
                results[key] = {
                    "train": len(ytr),
                    "test": len(yte),
                    "objective_after_10": float(trace[min(10, len(trace) - 1), 1]),
                    "final_objective": float(trace[-1, 1]),
                    "iterations_to_within_0.1pct": it_hit,
                    "seconds_to_within_0.1pct": t_hit,
                    "test_accuracy": acc,
                    "trace": trace.tolist(),
                }
                rows.append(
                    [
                        f"{pa} vs {pb}",
                        sigma,
                        name,
                        len(ytr),
                        float(trace[min(10, len(trace) - 1), 1]),
                        float(trace[-1, 1]),
                        it_hit if it_hit is not None else f"> {iterations}",
                        t_hit,
                        acc,
                    ]
                )
                traces[(pa, pb, sigma, name)] = trace
    table = markdown_table(
        [
            "pair",
            "sigma",
            "method",
            "train points",
            "objective after 10 its",
            f"objective after {iterations}",
            "iterations to 0.1% of best",
            "seconds to 0.1% of best",
            "test accuracy",
        ],
        rows,
    )
    table += (
        f"\nlambda = {LAM}, gamma = {GAMMA}; exact line search (Brent) on both; the Euclidean method's time includes "
        "inverting K + gamma I.\n"
    )
    save(out, "Projected Euclidean vs RKHS functional gradient (4.1.4)", results, table)

    plt = pyplot()
    main_sigma = 7.5
    fig, ax = plt.subplots(1, len(pairs), figsize=(5 * len(pairs), 4), squeeze=False)
    for j, (pa, pb) in enumerate(pairs):
        for name, color in (("RKHS (Alg. 7)", "tab:red"), ("projected Euclidean (Alg. 8)", "tab:green")):
            tr = traces[(pa, pb, main_sigma, name)]
            ax[0, j].plot(np.maximum(tr[:, 0], 1e-5), tr[:, 1], color=color, label=name)
        ax[0, j].set(xscale="log", yscale="log", xlabel="seconds", ylabel="objective (Eq. 4.10)")
        ax[0, j].set_title(f"{pa} vs {pb}, sigma = {main_sigma}")
        ax[0, j].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=110)


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
