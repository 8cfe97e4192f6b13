"""Optical character recognition as chain-structured MMSC (thesis 7.4.1): label every letter of a handwritten
word, the letters of a word being a chain whose label transitions the model scores.

The task fits its own model (:class:`~learch_torch.core.task.SelfFitting`): the linear chain model of
:mod:`learch_torch.structured` trained by the subgradient methods of chapter 7 on the structured margin, the
perceptron or the unstructured margin (``task.fit``), through the fit loop (checkpoints, resume, selection,
TensorBoard). It has no LEARCH examples: a word of L letters over 26 labels would need L x 26 + (L - 1) x 26^2
elements with dense features, where the factored chain needs L x 128 numbers.

Splits follow the 10 folds of Taskar's ``letter.data``: ``train_on=fold`` trains on fold ``task.fold`` and tests on
the others (the thesis's 600 training and 5,500 test words), ``train_on=rest`` trains on the other folds and
tests on fold ``task.fold`` (5,500 / 600); ``val_fold`` (not ``fold``) is taken out of the larger side as the
validation split (null: no validation).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from learch_torch.core.splits import check_split
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.task import FitReport, FitRun, FittedModel, Prediction
from learch_torch.structured import (
    ChainBatch,
    ChainFitSettings,
    ChainModel,
    chain_fit_steps,
    chain_metrics,
    pad_chains,
)
from learch_torch.structured.functional import (
    ExponentCache,
    FunctionalChainModel,
    FunctionalForm,
    functional_fit_steps,
    unary_gradient,
)
from learch_torch.structured.risks import objective
from learch_torch.tasks.base import FitsOnlyItself, check_query, query_path
from learch_torch.tasks.data_config import (
    check_choice,
    check_trainer_defaults,
    parse_data_config,
    parse_fields,
)
from learch_torch.tasks.ocr.glyphs import ALPHABET, HEIGHT, WIDTH, segment_word
from learch_torch.tasks.ocr.letters import (
    FOLDS,
    GeneratedOcr,
    OcrWords,
    generate,
    read_letter_data,
    write_letter_data,
)

TRAIN_ON = ("fold", "rest")
MODELS = ("linear", "functional")


@dataclass(frozen=True)
class OcrFit:
    """``task.fit``: how the chain model is fitted (:class:`~learch_torch.structured.ChainFitSettings`).

    Args:
        risk: ``structured`` (Eq. 7.4) | ``perceptron`` | ``unstructured`` (footnote 8) | ``independent``.
        method: ``batch`` | ``incremental`` (7.4.1) | ``online``.
        schedule, alpha0: the step size alpha_t (:class:`~learch_torch.core.step_sizes.StepSize`;
            ``sqrt`` with 0.5 is the thesis's 1 / (2 sqrt(t))).
        l2: lambda; null: 1 / (200 N) with N training words (7.4.1).
    """

    risk: str = "structured"
    method: str = "incremental"
    schedule: str = "sqrt"
    alpha0: float = 0.5
    l2: float | None = None

    def __post_init__(self) -> None:
        self.settings  # noqa: B018 - checked when built

    @property
    def settings(self) -> ChainFitSettings:
        """The fit's settings (one-line ``ValueError`` naming ``task.fit.KEY`` on a bad value)."""
        try:
            return ChainFitSettings(self.risk, self.method, StepSize(self.schedule, self.alpha0), self.l2)
        except ValueError as exc:
            raise ValueError(f"task.fit.{str(exc).replace('step_size.', '')}") from None


def functional_form(value: Mapping[str, Any] | FunctionalForm | None) -> FunctionalForm:
    """``task.functional`` as a :class:`~learch_torch.structured.functional.FunctionalForm` (one-line
    ``ValueError`` naming ``task.functional.KEY`` on a bad value)."""
    if isinstance(value, FunctionalForm):
        return value
    try:
        return parse_fields(FunctionalForm, value, "task.functional")
    except ValueError as exc:
        msg = str(exc)
        if msg.startswith("task.functional"):
            raise
        raise ValueError(
            "task.functional." + msg.replace("step_size.", "").replace("regressor.", "")
        ) from None


class LetterDataFormat:
    """``task.data.root`` is one ``letter.data`` file (:mod:`learch_torch.tasks.ocr.letters`); a split is the
    words of its folds under the default split rule (``fold=0``, ``train_on=fold``, ``val_fold=1``)."""

    def read_split(self, root: str | Path, split: str) -> list[Any]:
        words = read_letter_data(root)
        chosen = words.select(split_folds(split, 0, "fold", 1))
        return list(zip(chosen.words, chosen.images, chosen.folds.tolist(), chosen.ids.tolist(), strict=True))

    def write_split(self, root: str | Path, split: str, records: Sequence[Any]) -> Path:
        words = OcrWords(
            [r[0] for r in records],
            [r[1] for r in records],
            np.array([r[2] for r in records]),
            np.array([r[3] for r in records]),
        )
        return write_letter_data(root, words)


def split_folds(split: str, fold: int, train_on: str, val_fold: int | None) -> list[int]:
    """The folds of ``split`` (see the module docstring)."""
    check_split(split)
    others = [f for f in range(FOLDS) if f != fold and f != val_fold]
    if split == "val":
        return [] if val_fold is None else [val_fold]
    if (split == "train") == (train_on == "fold"):
        return [fold]
    return others


def letter_features(images: np.ndarray) -> np.ndarray:
    """(L, 128) float32 features of (L, 16, 8) letters: the pixels row by row (Taskar's features)."""
    return np.asarray(images, np.float32).reshape(len(images), HEIGHT * WIDTH)


class OcrTask(FitsOnlyItself):
    """Handwritten words, every letter labelled a-z by a chain model.

    Args:
        data: ``root`` (a ``letter.data`` file; null: generate) and ``generated``
            (:class:`~learch_torch.tasks.ocr.letters.GeneratedOcr` fields).
        fold: the fold 0-9 the split rule centres on.
        train_on: ``fold`` (train on it, test on the rest) | ``rest`` (train on the rest, test on it).
        val_fold: the validation fold (not ``fold``); null: no validation split.
        fit: :class:`OcrFit` fields.
        model: ``linear`` (the linear chain model) | ``functional`` (learned unary functions, fitted by
            functional gradient: :mod:`learch_torch.structured.functional`).
        functional: :class:`~learch_torch.structured.functional.FunctionalForm` fields (the risk and lambda of
            T are ``fit``'s).
        device: torch device of the features and the model.
        trainer_defaults: trainer options the task sets (``monitor: val/hamming``).
    """

    Generated = GeneratedOcr
    name = "ocr"
    own_model = "its own chain model"
    headline_metrics = ("hamming", "word_error")
    query_keys = ("image",)
    query_help = {"image": "a PNG of one handwritten word (or a strip of 16x8 letters); see docs/ocr.md"}
    data_format = LetterDataFormat()

    def __init__(
        self,
        data: dict[str, Any] | None = None,
        fold: int = 0,
        train_on: str = "fold",
        val_fold: int | None = 1,
        fit: dict[str, Any] | None = None,
        model: str = "linear",
        functional: dict[str, Any] | FunctionalForm = FunctionalForm(),  # noqa: B008 - frozen, shared safely
        device: str = "cpu",
        trainer_defaults: dict[str, Any] | None = None,
    ) -> None:
        self.root, self.generated = parse_data_config(data, GeneratedOcr)
        for key, v in (("fold", fold), ("val_fold", val_fold)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < FOLDS):
                raise ValueError(f"task.{key} must be an integer 0-{FOLDS - 1}, got {v!r}")
        if val_fold == fold:
            raise ValueError(
                f"task.val_fold={val_fold} is task.fold; give another fold or null (no validation)"
            )
        self.fold, self.val_fold = int(fold), val_fold
        self.train_on = check_choice(train_on, TRAIN_ON, "task.train_on")
        self.fit = parse_fields(OcrFit, fit, "task.fit")
        self.model = check_choice(model, MODELS, "task.model")
        self.functional = functional_form(functional)
        self.device = device
        self.trainer_defaults = check_trainer_defaults(trainer_defaults)
        self._words: OcrWords | None = None
        self._batches: dict[str, ChainBatch] = {}

    # ------------------------------------------------------------------ data
    @property
    def words(self) -> OcrWords:
        """Every word of the data set (read from ``data.root`` or generated once)."""
        if self._words is None:
            self._words = read_letter_data(self.root) if self.root else generate(self.generated)
        return self._words

    def split(self, split: str) -> OcrWords:
        """The words of ``split`` under the fold rule."""
        return self.words.select(split_folds(split, self.fold, self.train_on, self.val_fold))

    def chains(self, split: str) -> ChainBatch:
        """The words of ``split`` as a padded chain batch ((L, 128) pixel features, labels 0-25)."""
        if split not in self._batches:
            words = self.split(split)
            self._batches[split] = pad_chains(
                [letter_features(im) for im in words.images],
                [[ALPHABET.index(c) for c in w] for w in words.words],
                device=self.device,
            )
        return self._batches[split]

    def describe(self, split: str) -> str:
        w = self.split(split)
        folds = split_folds(split, self.fold, self.train_on, self.val_fold)
        return f"{split}: {len(w)} words ({w.letters} letters) from folds {folds}"

    # ------------------------------------------------------------------ SelfFitting
    def fit_steps(self, run: FitRun) -> Iterator[FitReport]:
        """The subgradient method of ``task.fit`` on the train words, one iteration per step (a pass for
        incremental and online); every report has ``train/`` and ``val/`` Hamming and word error,
        ``train/objective`` (c(w), Eq. 7.4) and ``val/objective`` (c(w) on the validation words)."""
        if self.model == "functional":
            yield from self._functional_steps(run)
            return
        train, val = self.chains("train"), self.chains("val")
        settings = self.fit.settings
        lam = settings.lam(len(train))
        start = None if run.resume is None else run.resume.model
        begin = 0 if run.resume is None else run.resume.iteration
        steps = chain_fit_steps(
            train,
            len(ALPHABET),
            settings,
            run.iterations,
            run.seed,
            start if isinstance(start, ChainModel) else None,
            begin,
        )
        for step in steps:
            row = {"train/objective": step.objective, "time/iteration": step.seconds}
            row.update({f"train/{k}": v for k, v in chain_metrics(step.model, train).items()})
            if len(val):
                row.update({f"val/{k}": v for k, v in chain_metrics(step.model, val).items()})
                row["val/objective"] = objective(step.model, val, settings.risk, lam)
            yield FitReport(step.t, row, step.model, {"lambda": lam})

    def _functional_steps(self, run: FitRun) -> Iterator[FitReport]:
        """``task.model=functional``: one functional step per iteration (a regressor fitted to the impulses of
        every training word), with the generator state ``run.resume`` continues from."""
        train, val = self.chains("train"), self.chains("val")
        settings = self.fit.settings
        lam = settings.lam(len(train))
        start = None if run.resume is None else run.resume.model
        steps = functional_fit_steps(
            train,
            len(ALPHABET),
            self.functional,
            settings,
            run.iterations,
            run.seed,
            start if isinstance(start, FunctionalChainModel) else None,
            0 if run.resume is None else run.resume.iteration,
            None if run.resume is None else run.resume.state["rng"],
        )
        train_cache, val_cache = ExponentCache(train, len(ALPHABET)), ExponentCache(val, len(ALPHABET))
        for step in steps:
            row = {"train/objective": step.objective, "time/iteration": step.seconds, **step.stats}
            row.update({f"train/{k}": v for k, v in train_cache.metrics(step.model).items()})
            if len(val):
                row.update({f"val/{k}": v for k, v in val_cache.metrics(step.model).items()})
                r, _ = unary_gradient(val_cache.unary(step.model), step.model.T, val, settings.risk)
                row["val/objective"] = float(r.mean()) + 0.5 * lam * float((step.model.T**2).sum())
            yield FitReport(step.t, row, step.model, {"lambda": lam, "rng": step.rng})

    def fitted_from_state(self, state: dict[str, Any]) -> ChainModel | FunctionalChainModel:
        if self.model == "functional" or state.get("kind") == "functional":
            if self.model != "functional" or state.get("kind") != "functional":
                raise ValueError(
                    f"the saved model is {'functional' if state.get('kind') == 'functional' else 'linear'} but "
                    f"task.model={self.model}; set task.model to match the checkpoint's run"
                )
            fmodel = FunctionalChainModel.from_state_dict(state, self.device)
            if fmodel.labels != len(ALPHABET) or fmodel.dim != HEIGHT * WIDTH:
                raise ValueError(
                    f"the saved model has {fmodel.labels} labels of {fmodel.dim} features; OCR has 26 of 128"
                )
            return fmodel
        model = ChainModel.from_state_dict(state)
        if model.labels != len(ALPHABET) or model.dim != HEIGHT * WIDTH:
            raise ValueError(
                f"the saved model has {model.labels} labels of {model.dim} features; OCR has 26 of 128"
            )
        return ChainModel(*(v.to(self.device) for v in (model.W, model.b, model.T)))

    def evaluate_fitted(self, model: FittedModel, split: str) -> dict[str, Any]:
        """``hamming`` and ``word_error`` on ``split``, with its word and letter counts."""
        assert isinstance(model, (ChainModel, FunctionalChainModel))
        batch = self.chains(split)
        return {"words": len(batch), "letters": int(batch.mask.sum()), **chain_metrics(model, batch)}

    def predict_fitted(
        self, model: FittedModel, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Label the letters of ``{"image": PNG}`` (segmented by :func:`~learch_torch.tasks.ocr.glyphs.segment_word`)."""
        assert isinstance(model, (ChainModel, FunctionalChainModel))
        check_query(query, self.query_keys, "image=WORD.png", self.query_keys, self.name)
        path = query_path(str(query["image"]), base_dir)
        if not path.is_file():
            raise FileNotFoundError(f"image {path} does not exist")
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise ValueError(f"image {path} is not a picture OpenCV can read")
        letters = segment_word(gray)
        batch = pad_chains([letter_features(letters)], [np.zeros(len(letters), np.int64)], device=self.device)
        labels = model.predict(batch)[0, : len(letters)].tolist()
        word = "".join(ALPHABET[i] for i in labels)
        return Prediction(
            {"image": str(path), "word": word, "letters": len(letters)},
            {"letters": letters_picture(letters, word)},
        )


def letters_picture(letters: np.ndarray, word: str, scale: int = 4) -> np.ndarray:
    """(H, W, 3) uint8 RGB: the 16 x 8 letters side by side (black ink on white), the labels beneath."""
    strip = np.concatenate([np.pad(1 - im, ((0, 0), (1, 1)), constant_values=1) for im in letters], axis=1)
    big = cv2.resize(
        (strip * 255).astype(np.uint8), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST
    )
    pic = np.full((big.shape[0] + 22, big.shape[1], 3), 255, np.uint8)
    pic[: big.shape[0]] = big[:, :, None]
    for i, c in enumerate(word):
        x = i * (WIDTH + 2) * scale + scale
        cv2.putText(
            pic, c, (x, big.shape[0] + 17), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (200, 30, 30), 1, cv2.LINE_AA
        )
    return pic
