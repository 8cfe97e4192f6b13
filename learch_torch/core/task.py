"""The :class:`Task` protocol: what a task module offers the trainer and the command-line applications.

Core knows no task. A task (``learch_torch/tasks/NAME``, or any importable class) builds its examples per split
from its data config, scores plans with its metrics, draws its pictures, reads and writes its user data format,
and answers inference queries. The applications (``learch-train``, ``learch-predict``, ``learch-evaluate``,
``learch-distill``) use only this protocol, so a new task is one class plus ``conf/task/NAME.yaml`` with its
``_target_``; nothing else is registered.

Queries and answers are the task's own JSON-able records (navigation: ``{"image", "start", "goal"}`` ->
``{"path", "cost"}``); pictures are (H, W, 3) uint8 RGB arrays the application writes as PNG files.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.example import Example, ExampleSet, ExampleShard, take_shard
from learch_torch.core.splits import SPLITS as SPLITS  # re-export: the name's old home
from learch_torch.planning.elements import ElementPlan


@dataclass
class Prediction:
    """A task's answer to one query.

    Attributes:
        answer: JSON-able record (lists, numbers, strings), written to ``prediction.json``/``predictions.json``.
        pictures: name -> (H, W, 3) uint8 RGB image, written as ``NAME.png`` (``NAME_i.png`` for query i).
    """

    answer: dict[str, Any]
    pictures: dict[str, np.ndarray] = field(default_factory=dict)


@runtime_checkable
class TaskHooks(Protocol):
    """What the trainer needs of a task beyond its examples: metrics and pictures of plans."""

    @property
    def headline_metrics(self) -> Sequence[str]:
        """Metric names (without split prefix) shown beside the objective in the progress bar."""
        ...

    def metrics(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """Task metrics of the (unaugmented) optimal ``plans`` under the learned ``costs``, one per example."""
        ...

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """(H, W, 3) uint8 RGB picture of one example: its demonstration, the loss-augmented and learned plans."""
        ...


@runtime_checkable
class DataFormat(Protocol):
    """A task's on-disk user data format: ``ROOT/{train,val,test}/...`` read and written as task records."""

    def read_split(self, root: str | Path, split: str) -> list[Any]:
        """Records of one split; bad files raise ``ValueError``/``FileNotFoundError`` naming the file."""
        ...

    def write_split(self, root: str | Path, split: str, records: Sequence[Any]) -> Path:
        """Write records of one split; returns the split folder."""
        ...


@runtime_checkable
class Task(TaskHooks, Protocol):
    """A learning task, as the applications see it.

    A task that fits something on its training data that prediction needs (e.g. a feature projection) also
    offers ``state_dict() -> dict`` and ``load_state_dict(dict)``: the trainer saves that state in every
    checkpoint (``"task_state"``) and the applications restore it, so a checkpoint alone predicts. An optional
    ``describe(split) -> str`` gives the one line ``learch-train`` prints about what a split holds (navigation:
    ``train: 32 images (128x128), 96 paths``); without it the example count is printed. An optional class
    attribute ``query_help`` (key -> one-line meaning) documents the ``query_keys`` in ``learch-predict --help``.

    Attributes:
        name: short name (the Hydra option ``task=NAME``).
        data_format: its user data format.
        query_keys: keys of a single query the predict application accepts as command-line overrides
            (navigation: ``image``, ``start``, ``goal``); empty when queries come only from a JSON file.
            ``learch-predict`` reads them from the class of the checkpoint's task (a class attribute; a task
            whose keys are an instance property is built to read them).
    """

    name: str

    @property
    def data_format(self) -> DataFormat: ...

    @property
    def query_keys(self) -> Sequence[str]: ...

    def examples(self, split: str) -> ExampleSet:
        """The examples of ``split`` (``train``, ``val`` or ``test``), from its data config."""
        ...

    def predict(
        self, model: CostFunction, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Answer one query with a learned cost function; relative file names resolve against ``base_dir``.

        Bad queries raise ``ValueError`` naming the key and what is expected.
        """
        ...


@runtime_checkable
class AdditiveMetrics(Protocol):
    """Optional: a task whose metrics are ratios of sums over examples (pedestrian and taxi: NLL per step,
    accuracy per decision). ``metrics`` is ``combine_metrics(metric_parts(...))``, so a backend that holds the
    examples in shards gathers the parts (in example order) and combines them exactly as the task would: the
    Ray backend's metrics then equal the local ones. A task whose parts cannot be computed shard by shard (a
    random stream shared across examples) sets ``shardable_metrics`` to False; the Ray backend refuses it."""

    shardable_metrics: bool

    def metric_parts(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> list[dict[str, float]]:
        """Per example, the additive parts of the metrics (sums and counts), in example order."""
        ...

    def combine_metrics(self, parts: Sequence[Mapping[str, float]]) -> dict[str, float]:
        """The metrics of the examples whose parts are ``parts`` (in example order)."""
        ...


@runtime_checkable
class HasBaselines(Protocol):
    """A task whose docs compare the learned costs with simple rules a user would try first (grasp: the best
    fixed cell); ``learch-evaluate`` reports each as ``baseline_NAME`` beside ``baseline_uniform``.

    A task may set the class attribute ``baselines_fit_on_train = False`` when no rule is fitted (then
    ``learch-evaluate`` passes an empty ``train`` and never reads that split); without it, train is read.
    """

    def baselines(self, train: ExampleSet, examples: ExampleSet) -> dict[str, list[np.ndarray]]:
        """Per baseline name, per example of ``examples`` (M_i,) costs whose plans are that rule's answers;
        fitted on ``train`` only."""
        ...


@runtime_checkable
class HasBaselineMetrics(Protocol):
    """Optional: a task whose baselines are policies, not costs (taxi's Markov model of transitions knows no
    destination, so no cost function plans like it): the task scores each on a split with its own metrics, fitted
    on its train split; ``learch-evaluate`` reports each as ``baseline_NAME``, for models the task fits itself
    too."""

    def baseline_metrics(self, split: str) -> dict[str, dict[str, float]]:
        """Per baseline name, the task's metrics of that rule on ``split`` (``FileNotFoundError`` or
        ``ValueError`` when a split it fits on cannot be read)."""
        ...


@runtime_checkable
class HasScaleNote(Protocol):
    """Optional: a task that can tell when a query is at another scale than its training data (features in
    pixels on a map of another ground resolution); ``learch-predict`` prints the line as a ``note:``."""

    def scale_note(self, query: Mapping[str, Any], base_dir: Path | None = None) -> str | None:
        """One line when ``query``'s data is much larger or smaller than the training data, else None."""
        ...


@runtime_checkable
class HasPictures(Protocol):
    """Optional: a task whose picture for ``learch-evaluate pictures=true`` differs from its ``render``.

    ``learch-evaluate pictures=true`` writes one PNG per example of the split: the demonstrated against the
    learned plan over the learned costs, with a title, a legend, a colour bar and a scale bar. It draws with
    :meth:`draw` where a task offers it and with ``render(example, costs, None, plan)`` (no loss-augmented plan)
    otherwise; a task whose drawing raises ``NotImplementedError`` has no pictures (the tool says so)."""

    def draw(self, example: Example, costs: np.ndarray, plan: ElementPlan) -> np.ndarray:
        """(H, W, 3) uint8 RGB picture of ``example``'s demonstration and the learned ``plan`` under ``costs``."""
        ...


@runtime_checkable
class FittedModel(Protocol):
    """A model a task fits itself (not a LEARCH cost function), saved in checkpoints by its state."""

    def state_dict(self) -> dict[str, Any]: ...


@dataclass
class FitResume:
    """Where a resumed :class:`SelfFitting` fit continues (``trainer.resume=true``, from ``last.pt``).

    Attributes:
        iteration: the last completed iteration t; the fit reports t + 1, ... and not t = 0 again.
        model: the iterate after iteration t (rebuilt by ``fitted_from_state``).
        state: the ``state`` the fit reported with iteration t (optimiser moments, schedule position, exact
            parameters): what it needs to continue as if never interrupted.
    """

    iteration: int
    model: FittedModel
    state: dict[str, Any]


@dataclass
class FitRun:
    """What the fit loop hands a :class:`SelfFitting` task's ``fit_steps``.

    Attributes:
        iterations: optimiser iterations in all (``trainer.iterations``; a resumed fit does the rest).
        seed: the run's seed (``trainer.seed``).
        threads: CPU threads the fit may use.
        resume: ``None`` for a new fit, else where to continue (:class:`FitResume`).
    """

    iterations: int
    seed: int
    threads: int
    resume: FitResume | None = None


@dataclass
class FitReport:
    """One iteration of a task's own fit, as ``fit_steps`` yields it.

    Attributes:
        t: the iteration (0: the initial model, before any step).
        row: its metrics (``train/...``, ``val/...``, ``time/...`` keys; ``val/objective`` is what
            ``trainer.monitor`` selects ``best.pt`` by by default).
        model: the iterate after iteration t.
        state: what the fit needs to continue after t (saved in ``last.pt``, handed back as
            :attr:`FitRun.resume`).
    """

    t: int
    row: dict[str, float]
    model: FittedModel
    state: dict[str, Any]


@runtime_checkable
class SelfFitting(Protocol):
    """Optional task hook: a task whose configured model is not a LEARCH cost function fits it itself.

    ``learch-train`` runs :meth:`fit_steps` in the fit loop (:class:`~learch_torch.core.task_fit.TaskFitRun`)
    instead of a LEARCH learner when :meth:`fits_itself` is true (the learner and regressor configs are then
    unused); ``learch-evaluate`` and ``learch-predict`` rebuild the model
    from a checkpoint with :meth:`fitted_from_state` and call :meth:`evaluate_fitted` / :meth:`predict_fitted`.
    (Pedestrian and taxi ``task.model=gibbs|iohc``: the linear Gibbs / IOHC models of thesis chapter 9 and
    their own optimiser.)
    """

    def fits_itself(self) -> bool:
        """True when the configured model is fitted by :meth:`fit`, not by a LEARCH learner."""
        ...

    def fit_steps(self, run: FitRun) -> Iterator[FitReport]:
        """Fit the model on the train split one iteration at a time: yield iteration 0 (the initial model),
        then every iteration (validation metrics included), up to ``run.iterations``; the fit loop decides
        when to stop pulling (early stopping). With ``run.resume`` start after its iteration (no iteration 0),
        so that the reports equal those of an uninterrupted fit (to floating-point tolerance)."""
        ...

    def fitted_from_state(self, state: dict[str, Any]) -> FittedModel:
        """The model saved by ``state_dict()`` (``ValueError`` if it does not fit this task's config)."""
        ...

    def evaluate_fitted(self, model: FittedModel, split: str) -> dict[str, Any]:
        """The task's metrics of ``model`` on ``split``."""
        ...

    def predict_fitted(
        self, model: FittedModel, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Answer one query with ``model`` (as :meth:`Task.predict`)."""
        ...


def fits_itself(task: object) -> bool:
    """Whether ``task`` implements :class:`SelfFitting` and its configured model is fitted by the task."""
    return isinstance(task, SelfFitting) and bool(task.fits_itself())


@runtime_checkable
class ShardedTask(Protocol):
    """Optional: a task that builds one shard of a split without building the rest (the Ray backend's workers,
    docs/scale.md). Use :func:`examples_shard`, which falls back to slicing ``examples(split)``."""

    def examples_shard(self, split: str, shard_index: int, num_shards: int) -> ExampleShard:
        """Shard ``shard_index`` of ``num_shards`` of ``split``: the same examples, blocks, ids and order as
        ``take_shard(self.examples(split), shard_index, num_shards)``, building only the shard's blocks."""
        ...


def examples_shard(task: Any, split: str, shard_index: int, num_shards: int) -> ExampleShard:
    """The task's ``examples_shard`` when it has one, else :func:`take_shard` of ``task.examples(split)``."""
    fn = getattr(task, "examples_shard", None)
    if callable(fn):
        return fn(split, int(shard_index), int(num_shards))
    return take_shard(task.examples(split), int(shard_index), int(num_shards))


def check_task(task: object, where: str = "task") -> Task:
    """``task`` if it implements :class:`Task`, else a ``TypeError`` naming what is missing."""
    missing = [
        name
        for name in (
            "name",
            "data_format",
            "query_keys",
            "headline_metrics",
            "examples",
            "metrics",
            "render",
            "predict",
        )
        if not hasattr(task, name)
    ]
    if missing:
        raise TypeError(
            f"{where} {type(task).__module__}.{type(task).__qualname__} does not implement the Task protocol "
            f"(learch_torch.core.task.Task): it lacks {missing}"
        )
    return task  # type: ignore[return-value]


def build_task(task_cfg: Any, where: str) -> Task:
    """Instantiate a task config; the task's own ValueError/TypeError come through unwrapped.

    Args:
        task_cfg: a Hydra config with the task's ``_target_`` (an OmegaConf node or a plain mapping).
        where: how error messages name the config (``task=navigation``, ``the checkpoint's task (PATH)``).

    Returns:
        The task, checked against :class:`Task` (:func:`check_task`).

    Raises:
        ValueError, TypeError, FileNotFoundError: the task's own, from its constructor.
        TypeError: the object built does not implement :class:`Task`.
    """
    from hydra.errors import InstantiationException  # imported here: core itself needs no Hydra
    from hydra.utils import instantiate

    try:
        task = instantiate(task_cfg, _convert_="all")
    except InstantiationException as exc:
        if isinstance(exc.__cause__, (ValueError, TypeError, FileNotFoundError)):
            raise exc.__cause__ from None
        raise
    return check_task(task, where)
