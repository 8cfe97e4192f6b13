"""Table 9.2 analogue (thesis 9.5.2): taxi turn prediction on generated road networks with simulated drivers.

For every data seed: generate a network, hidden driver preferences and trips (train / val / test), then
evaluate on the test trips, with every setting chosen on the validation trips only:

* Random guess (uniform over the intersection's out-segments),
* Markov model (next segment given the current segment, counts from the training trips; smoothing on val),
* MaxEnt IOC (Full) (Ziebart et al.: the MaxEnt path distribution of linear costs over the basic + per-segment
  features, soft cost-to-go by the compiled soft planner, :func:`~learch_torch.iohc.graph_models.fit_graph_maxent`;
  T = 1, which the linear weights absorb; no value features),
* Gibbs (Basic / Full) (Eq. 9.1: cost features only; Full adds a unique cost per segment),
* IOHC (Basic / Full) (Eq. 9.2: plus the value features "driven this segment before on this trip" and "leads to
  an intersection already visited"),

the linear models by :func:`~learch_torch.iohc.graph_models.fit_graph_model` (log-weights, per-coordinate
Adam steps; the step size and, for Full, the L2 on the per-segment weights picked by validation NLL, the iterate
with the lowest validation NLL kept). Prints and writes ``OUT/table9_2.md`` and ``OUT/results.json``: accuracy of
the most likely next turn and mean log probability of the driver's turns, mean and worst over seeds.

    python scripts/repro_taxi.py --seeds 0 1 2 --out outputs/taxi
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.iohc.graph_models import (
    GraphDemos,
    MarkovModel,
    fit_graph_maxent,
    fit_graph_model,
    log_probs,
    maxent_log_probs,
    random_guess_metrics,
    turn_metrics,
)
from learch_torch.tasks.taxi.data import GeneratedTaxi, generate
from learch_torch.tasks.taxi.network import BASE_FEATURES

ROWS = (
    "Random Guess",
    "Markov Model",
    "MaxEnt IOC (Full)",
    "Gibbs (Basic)",
    "IOHC (Basic)",
    "Gibbs (Full)",
    "IOHC (Full)",
)
THESIS = {
    "Random Guess": (46.4, -0.781),
    "Markov Model": (86.2, -0.319),
    "MaxEnt IOC (Full)": (91.0, -0.240),
    "Gibbs (Basic)": (88.8, -0.319),
    "IOHC (Basic)": (90.8, -0.246),
    "Gibbs (Full)": (89.9, -0.294),
    "IOHC (Full)": (91.9, -0.226),
}


def segment_start(d: int, k: int, init_segment: float) -> tuple[np.ndarray, np.ndarray]:
    """The starting cost weights of ``d`` features (1 on the ``k`` base features, ``init_segment`` on the
    per-segment ones after them) and the L2 mask (the per-segment weights)."""
    init = np.ones(d)
    init[k:] = init_segment
    mask = np.zeros(d, bool)
    mask[k:] = True
    return init, mask


def best_fit(
    fit: Callable[..., Any], lrs: Sequence[float], l2s: Sequence[float]
) -> tuple[float, float, float, Any]:
    """``fit(lr=lr, l2=l2)`` at every step size and L2; the one of the lowest validation NLL per step (the first
    on a tie) as (that NLL, lr, l2, fit)."""
    fits = []
    for lr in lrs:
        for l2 in l2s:
            f = fit(lr=lr, l2=l2)
            fits.append((min(r["val_nll_per_step"] for r in f.history), lr, l2, f))
    return min(fits, key=lambda x: x[0])


def record(
    out: dict[str, dict],
    label: str,
    seed: int,
    t0: float,
    metrics: dict[str, float],
    chosen: tuple[float, float, float, Any],
    k: int,
    extra: dict[str, Any],
) -> None:
    """Write row ``label`` of ``out``: the test ``metrics``, the ``chosen`` setting of :func:`best_fit`,
    ``extra``, the base-feature weights (the first ``k``) and the seconds since ``t0``; print it."""
    v, lr, l2, f = chosen
    out[label] = {
        **metrics,
        "lr": lr,
        "l2": l2,
        "best_iteration": f.best_iteration,
        "val_nll": v,
        **extra,
        "w_c_basic": f.model.w_c[:k].tolist(),
        "seconds": time.perf_counter() - t0,
    }
    print(
        f"  seed {seed} {label}: {metrics} (lr {lr}, l2 {l2}, it {f.best_iteration}, "
        f"{time.perf_counter() - t0:.0f} s)",
        flush=True,
    )


def run_seed(seed: int, args: argparse.Namespace) -> dict[str, dict]:
    """Every row of the table on the data of one seed (settings chosen on its validation trips)."""
    data = generate(GeneratedTaxi(seed=seed, num_train=args.train, num_val=args.val, num_test=args.test))
    net = data.network
    trips = {s: [n for _, n in t] for s, t in data.trips.items()}
    out: dict[str, dict] = {}
    basic = {s: GraphDemos(net.graph, net.features(False), t) for s, t in trips.items()}
    te = basic["test"]
    out["Random Guess"] = random_guess_metrics(te)
    best = max(
        args.alphas,
        key=lambda a: turn_metrics(
            MarkovModel.fit(basic["train"], a).log_probs(basic["val"]), basic["val"].chosen
        )["log_prob"],
    )
    out["Markov Model"] = {
        **turn_metrics(MarkovModel.fit(basic["train"], best).log_probs(te), te.chosen),
        "alpha": best,
    }
    full = {s: GraphDemos(net.graph, net.features(True), t) for s, t in trips.items()}
    k = len(BASE_FEATURES)
    init, mask = segment_start(full["train"].dims[1], k, args.init_segment)
    t0 = time.perf_counter()
    v, lr, l2, f = best_fit(
        partial(
            fit_graph_maxent,
            full["train"],
            iterations=args.iterations,
            l2_mask=mask,
            init_c=init,
            val=full["val"],
        ),
        args.lrs,
        args.l2s,
    )
    m = turn_metrics(maxent_log_probs(full["test"], f.model.w_c), full["test"].chosen)
    record(out, "MaxEnt IOC (Full)", seed, t0, m, (v, lr, l2, f), k, {})
    for variant, demos in (("Basic", basic), ("Full", full)):
        init, mask = segment_start(demos["train"].dims[1], k, args.init_segment)
        for kind, name in (("gibbs", "Gibbs"), ("iohc", "IOHC")):
            t0 = time.perf_counter()
            v, lr, l2, f = best_fit(
                partial(
                    fit_graph_model,
                    demos["train"],
                    model=kind,
                    iterations=args.iterations,
                    l2_mask=mask,
                    init_c=init,
                    val=demos["val"],
                ),
                args.lrs,
                args.l2s if variant == "Full" else (0.0,),
            )
            m = turn_metrics(log_probs(demos["test"], f.model), demos["test"].chosen)
            w_v = f.model.w_v.tolist() if kind == "iohc" else []
            record(out, f"{name} ({variant})", seed, t0, m, (v, lr, l2, f), k, {"w_v": w_v})
    out["_data"] = {
        "nodes": net.num_nodes,
        "segments": net.num_edges,
        **{f"{s}_turns": int(full[s].num_steps) for s in full},
        **{f"{s}_trips": len(trips[s]) for s in trips},
    }
    return out


def table(results: dict[int, dict]) -> str:
    """The markdown table: mean and worst over seeds beside the thesis's numbers."""
    seeds = sorted(results)
    lines = [
        f"Table 9.2 analogue: {len(seeds)} data seeds {seeds}, test turns per seed "
        + ", ".join(str(results[s]["_data"]["test_turns"]) for s in seeds),
        "",
        "| Model | Accuracy mean | Accuracy worst | Log prob mean | Log prob worst | thesis acc | thesis log p |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        acc = np.array([results[s][row]["accuracy"] for s in seeds]) * 100
        lp = np.array([results[s][row]["log_prob"] for s in seeds])
        ta, tl = THESIS[row]
        lines.append(
            f"| {row} | {acc.mean():.1f}% | {acc.min():.1f}% | {lp.mean():.3f} | {lp.min():.3f} | {ta}% | {tl} |"
        )
    return "\n".join(lines)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_taxi.py``."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--train", type=int, default=250)
    ap.add_argument("--val", type=int, default=100)
    ap.add_argument("--test", type=int, default=250)
    ap.add_argument("--iterations", type=int, default=50)
    ap.add_argument("--lrs", type=float, nargs="+", default=[0.1, 0.3])
    ap.add_argument("--l2s", type=float, nargs="+", default=[0.0])
    ap.add_argument("--alphas", type=float, nargs="+", default=[0.01, 0.1, 0.5, 1.0, 2.0])
    ap.add_argument("--init-segment", type=float, default=0.01, help="starting per-segment weight (Full)")
    ap.add_argument("--out", type=Path, default=Path("outputs/taxi"))
    return ap


def run(args: argparse.Namespace) -> None:
    """Fit every model on every seed; print and write ``table9_2.md`` and ``results.json`` into ``--out``."""
    t0 = time.perf_counter()
    results = {}
    for s in args.seeds:
        results[s] = run_seed(s, args)
    text = table(results)
    print(text)
    print(f"total {time.perf_counter() - t0:.0f} s")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table9_2.md").write_text(text + "\n")
    (args.out / "results.json").write_text(json.dumps({str(k): v for k, v in results.items()}, indent=1))
    worse = [
        f"seed {s} {v}"
        for s in results
        for v in ("Basic", "Full")
        for key in ("accuracy", "log_prob")
        if results[s][f"IOHC ({v})"][key] <= results[s][f"Gibbs ({v})"][key]
    ]
    print(
        "IOHC beats Gibbs in accuracy and log probability on every seed"
        if not worse
        else f"IOHC not better: {worse}"
    )


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
