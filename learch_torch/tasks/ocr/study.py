"""The OCR study of thesis 7.4.1 / Fig. 7.1: 10-fold cross-validation of the chain model under the structured
margin, the perceptron and the unstructured margin, Hamming and word error per iteration on the training and
test words, and the runtime of the whole run (``scripts/repro_ocr.py`` writes docs/results/ocr.md from it)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from learch_torch.core.step_sizes import StepSize
from learch_torch.structured import ChainFitSettings, chain_fit_steps, chain_metrics, pad_chains
from learch_torch.structured.chain import ChainBatch
from learch_torch.structured.functional import ExponentCache, FunctionalForm, functional_fit_steps
from learch_torch.tasks.ocr.glyphs import ALPHABET
from learch_torch.tasks.ocr.letters import FOLDS, OcrWords
from learch_torch.tasks.ocr.task import letter_features, split_folds

METRICS = ("train/hamming", "train/word_error", "test/hamming", "test/word_error")


@dataclass
class CvCurves:
    """One risk's cross-validation run.

    Attributes:
        risk: the risk.
        curves: metric (:data:`METRICS`) -> (F, T + 1) values per fold and iteration 0..T.
        seconds: wall time of the whole run (every fold's fit and evaluation).
        fit_seconds: the part of it spent in the subgradient steps.
        train_words, test_words: words per fold on each side (mean).
    """

    risk: str
    curves: dict[str, np.ndarray]
    seconds: float
    fit_seconds: float
    train_words: float
    test_words: float

    def mean(self, metric: str) -> np.ndarray:
        """(T + 1,) the metric averaged over folds."""
        return self.curves[metric].mean(0)

    def worst(self, metric: str) -> np.ndarray:
        """(T + 1,) the largest value over folds."""
        return self.curves[metric].max(0)


def as_chains(words: OcrWords) -> ChainBatch:
    """The words as a chain batch of pixel features and labels 0-25."""
    return pad_chains(
        [letter_features(im) for im in words.images], [[ALPHABET.index(c) for c in w] for w in words.words]
    )


def cross_validate(
    words: OcrWords,
    risk: str,
    iterations: int,
    *,
    train_on: str = "fold",
    folds: Sequence[int] = tuple(range(FOLDS)),
    method: str = "incremental",
    step_size: StepSize | None = None,
    l2: float | None = None,
    seed: int = 0,
    functional: FunctionalForm | None = None,
) -> CvCurves:
    """Fit one model per fold (``train_on=fold``: train on the fold, test on the other nine; ``rest``: the
    reverse) and record :data:`METRICS` after every iteration (no validation split: the thesis's protocol).

    Args:
        words: the word set (with its folds).
        risk, method, step_size, l2: the fit (:class:`~learch_torch.structured.ChainFitSettings`; step size
            default 1 / (2 sqrt(t)), lambda default 1 / (200 N)).
        iterations: passes per fold.
        train_on, folds: the split rule and the folds to run.
        seed: the seed of the passes' orders.
        functional: fit the functional-gradient form instead (:mod:`learch_torch.structured.functional`, with
            ``risk`` and ``l2``; one functional step per iteration); the curves are named ``functional``.
    """
    settings = ChainFitSettings(risk, method, step_size or StepSize("sqrt", 0.5), l2)
    curves = {m: np.zeros((len(folds), iterations + 1)) for m in METRICS}
    sizes, fitting = [], 0.0
    tic = time.perf_counter()
    for f, fold in enumerate(folds):
        train = as_chains(words.select(split_folds("train", fold, train_on, None)))
        test = as_chains(words.select(split_folds("test", fold, train_on, None)))
        sizes.append((len(train), len(test)))
        if functional is not None:
            fitting += _functional_fold(
                train, test, (functional, settings), iterations, seed + fold, curves, f
            )
            continue
        for step in chain_fit_steps(train, len(ALPHABET), settings, iterations, seed=seed + fold):
            fitting += step.seconds
            for side, batch in (("train", train), ("test", test)):
                for key, v in chain_metrics(step.model, batch).items():
                    curves[f"{side}/{key}"][f, step.t] = v
    seconds = time.perf_counter() - tic
    n = np.asarray(sizes, float).mean(0)
    name = "functional" if functional is not None else risk
    return CvCurves(name, curves, seconds, fitting, float(n[0]), float(n[1]))


def _functional_fold(
    train: ChainBatch,
    test: ChainBatch,
    settings: tuple[FunctionalForm, ChainFitSettings],
    iterations: int,
    seed: int,
    curves: dict[str, np.ndarray],
    f: int,
) -> float:
    """One fold of the functional form: fill row ``f`` of ``curves``; returns the seconds of the steps."""
    caches = {side: ExponentCache(batch, len(ALPHABET)) for side, batch in (("train", train), ("test", test))}
    fitting = 0.0
    for step in functional_fit_steps(train, len(ALPHABET), *settings, iterations, seed=seed):
        fitting += step.seconds
        for side, cache in caches.items():
            for key, v in cache.metrics(step.model).items():
                curves[f"{side}/{key}"][f, step.t] = v
    return fitting
