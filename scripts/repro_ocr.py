"""Reproduce Fig. 7.1 and the OCR numbers of thesis 7.4.1 on the generated handwriting-like words (or a real
letter.data): 10-fold cross-validation, Hamming and word error per iteration on the training and test words,
structured margin vs perceptron vs unstructured margin, step size 1 / (2 sqrt(t)) and lambda = 1 / (200 N).

    python scripts/repro_ocr.py [--data letter.data] [--words 6000] [--seed 0] [--iterations 10]
        [--rest-iterations 3] [--out docs/results/ocr.md] [--risks structured,perceptron,...] [--folds 0,1,...]
        [--functional-iterations 0] [--functional-link linear] [--functional-alpha0 2.0] [--functional-members 8]
        [--functional-steps 150]

``--functional-iterations N`` adds a row for the functional-gradient form (``task.model=functional``: learned
unary functions, one MLP-ensemble fit per iteration, structured margin) after N iterations.

Writes the markdown table (and a picture of the curves beside it) and prints it.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import torch

from learch_torch.structured.functional import FunctionalForm
from learch_torch.tasks.ocr.letters import FOLDS, GeneratedOcr, generate, read_letter_data
from learch_torch.tasks.ocr.study import METRICS, CvCurves, cross_validate

ROOT = Path(__file__).resolve().parents[1]
RISKS = ("structured", "perceptron", "unstructured", "independent")


def _row(c: CvCurves, t: int | None = None) -> str:
    t = -1 if t is None else t
    cells = [f"{c.mean(m)[t]:.3f} ({c.worst(m)[t]:.3f})" for m in METRICS]
    return f"| {c.risk} | {' | '.join(cells)} | {c.seconds:.0f} s ({c.fit_seconds:.0f} s) |"


def _curves_picture(runs: list[CvCurves], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {
        "structured": "green",
        "perceptron": "blue",
        "unstructured": "red",
        "independent": "orange",
        "functional": "purple",
    }
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, kind in zip(axes, ("hamming", "word_error"), strict=True):
        for c in runs:
            for side, style in (("test", "-"), ("train", "--")):
                ax.plot(c.mean(f"{side}/{kind}"), style, color=colours[c.risk], label=f"{c.risk} {side}")
        ax.set_xlabel("iteration (pass over the training words)")
        ax.set_ylabel(f"{kind.replace('_', ' ')} (mean of 10 folds)")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--data", default=None, help="a letter.data file (default: generate --words words with --seed)"
    )
    ap.add_argument("--words", type=int, default=6000, help="generated words")
    ap.add_argument("--seed", type=int, default=0, help="seed of the generated words")
    ap.add_argument("--iterations", type=int, default=10, help="passes per fold (600 training words)")
    ap.add_argument(
        "--rest-iterations", type=int, default=3, help="passes per fold, training on 9 folds (0: skip)"
    )
    ap.add_argument(
        "--out", default=str(ROOT / "docs" / "results" / "ocr.md"), help="the markdown file to write"
    )
    ap.add_argument(
        "--risks", default=",".join(RISKS), help="the linear model's risks to run, comma separated"
    )
    ap.add_argument("--folds", default=None, help="the folds to run, comma separated (default: all 10)")
    ap.add_argument(
        "--functional-iterations", type=int, default=0, help="iterations of the functional form (0: skip it)"
    )
    ap.add_argument("--functional-link", default="linear", help="its link: linear | exp")
    ap.add_argument("--functional-alpha0", type=float, default=2.0, help="its step size alpha0 / sqrt(t)")
    ap.add_argument("--functional-members", type=int, default=8, help="MLP ensemble members per fit")
    ap.add_argument("--functional-steps", type=int, default=150, help="Adam steps per fit")
    a = ap.parse_args(argv)
    risks = [r for r in a.risks.split(",") if r]
    if not risks or any(r not in RISKS for r in risks):
        ap.error(f"--risks must be a comma-separated subset of {','.join(RISKS)}, got {a.risks!r}")
    try:
        folds = tuple(range(FOLDS)) if a.folds is None else tuple(int(f) for f in a.folds.split(","))
    except ValueError:
        folds = ()
    if not folds or any(not 0 <= f < FOLDS for f in folds):
        ap.error(f"--folds must be comma-separated folds 0-{FOLDS - 1}, got {a.folds!r}")
    a.fold_count = len(folds)
    torch.set_num_threads(1)
    tic = time.perf_counter()
    words = read_letter_data(a.data) if a.data else generate(GeneratedOcr(seed=a.seed, words=a.words))
    made = time.perf_counter() - tic
    runs = [cross_validate(words, r, a.iterations, folds=folds) for r in risks]
    if a.functional_iterations:
        settings = FunctionalForm(
            a.functional_link,
            "sqrt",
            a.functional_alpha0,
            members=a.functional_members,
            steps=a.functional_steps,
        )
        runs.append(
            cross_validate(words, "structured", a.functional_iterations, folds=folds, functional=settings)
        )
    rest = (
        [cross_validate(words, "structured", a.rest_iterations, train_on="rest", folds=folds)]
        if a.rest_iterations
        else []
    )
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    _curves_picture(runs, out.with_suffix(".png"))
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    source = a.data or f"generated, {a.words} words, seed {a.seed} ({made:.0f} s to generate)"
    lines = _page(
        a, runs, rest, f"{source}; {time.strftime('%Y-%m-%d')}, commit {commit}", out.with_suffix(".png").name
    )
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


def _extra_flags(a: argparse.Namespace) -> str:
    """The command line's flags beyond the default ones, as given."""
    out = "" if a.risks == ",".join(RISKS) else f" --risks {a.risks}"
    out += "" if a.folds is None else f" --folds {a.folds}"
    if a.functional_iterations:
        out += (
            f" --functional-iterations {a.functional_iterations} --functional-link {a.functional_link} "
            f"--functional-alpha0 {a.functional_alpha0:g} --functional-members {a.functional_members} "
            f"--functional-steps {a.functional_steps}"
        )
    return out


def _page(
    a: argparse.Namespace, runs: list[CvCurves], rest: list[CvCurves], source: str, picture: str
) -> list[str]:
    """The lines of the results page."""
    head = "| risk | train Hamming | train word error | test Hamming | test word error | whole CV run |\n|---|---|---|---|---|---|"
    lines = [
        "# OCR: structured margin vs perceptron vs unstructured margin (thesis 7.4.1, Fig. 7.1)",
        "",
        f"Command: `python scripts/repro_ocr.py --words {a.words} --seed {a.seed} --iterations {a.iterations} "
        f"--rest-iterations {a.rest_iterations}{_extra_flags(a)}`; data: {source}, "
        f"{platform.processor() or platform.machine()}, torch {torch.__version__}, one thread.",
        "",
        f"Incremental subgradient method, alpha_t = 1/(2 sqrt(t)), lambda = 1/(200 N); 10-fold CV, training on one "
        f"fold ({runs[0].train_words:.0f} words), testing on the other nine ({runs[0].test_words:.0f}). Each cell: "
        f"mean over the {a.fold_count} folds (worst fold) after iteration {a.iterations}"
        + (f" ({a.functional_iterations} for the functional form)" if a.functional_iterations else "")
        + "; the last column is the wall time of "
        f"the whole {a.fold_count}-fold run (fits and per-iteration evaluation; in brackets the subgradient steps alone).",
        "",
        head,
        *(_row(c) for c in runs),
        "",
        "Best iteration of the mean test Hamming error: "
        + ", ".join(
            f"{c.risk} {c.mean('test/hamming').min():.3f} at {int(c.mean('test/hamming').argmin())}"
            for c in runs
        )
        + ".",
        "",
        f"![Fig. 7.1 reproduced: mean test (solid) and train (dashed) error per iteration]({picture})",
        "",
        *(
            "Mean test Hamming error of the functional form every 5 iterations (0, 5, ...): "
            + ", ".join(f"{v:.3f}" for v in c.mean("test/hamming")[::5])
            + "."
            for c in runs
            if c.risk == "functional"
        ),
        "",
    ]
    if rest:
        c = rest[0]
        lines += [
            f"Training on nine folds ({c.train_words:.0f} words), testing on the tenth ({c.test_words:.0f}), structured "
            f"margin, after iteration {a.rest_iterations}:",
            "",
            head,
            _row(c),
            "",
        ]
    s = runs[0]
    lines += [
        "| | thesis (Taskar's OCR set) | here |",
        "|---|---|---|",
        f"| average test error, 600 training words | 0.20 | {s.mean('test/hamming')[-1]:.3f} (Hamming) |",
        "| average test error, 5,500 training words | 0.13 | "
        + (f"{rest[0].mean('test/hamming')[-1]:.3f} (Hamming) |" if rest else "not run |"),
        f"| whole 10-fold run, structured margin | 17 s | {s.seconds:.0f} s ({s.fit_seconds:.0f} s of steps) |",
        "",
    ]
    return lines


if __name__ == "__main__":
    sys.exit(main())
