"""A model its task fits itself, as a run of the fit loop (the ``task`` checkpoint family).

:class:`TaskFitRun` pulls one :class:`~learch_torch.core.task.FitReport` per iteration from a
:class:`~learch_torch.core.task.SelfFitting` task's ``fit_steps`` (pedestrian and taxi ``task.model=gibbs|iohc``:
Algorithm 15's exponentiated-gradient step, Adam for taxi), so checkpoints, resume, selection, early stopping
and logging are the fit loop's (:func:`~learch_torch.engine.fit_loop`), as for every LEARCH learner.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from learch_torch.core.learners.base import state_of
from learch_torch.core.task import FitReport, FitResume, FitRun, FittedModel, SelfFitting


class TaskFitRun:
    """A :class:`~learch_torch.engine.Fittable` over a task's own fit.

    Args:
        task: the task (its configured model is fitted by :meth:`SelfFitting.fit_steps`).
        run: iterations, seed and threads of the fit.
        resumed: the ``last.pt`` to continue from (upgraded to the current schema), or None.
        what: how error messages name the run (``task=taxi with task.model=iohc``).
    """

    family = "task"

    def __init__(
        self, task: SelfFitting, run: FitRun, resumed: Mapping[str, Any] | None = None, what: str = "the task"
    ) -> None:
        self.task, self.start = task, 0
        self._validated: bool | None = None
        if resumed is not None:
            if resumed.get("family") != "task" or "fit_state" not in resumed:
                raise ValueError(
                    f"trainer.resume=true: the run's last.pt is not a checkpoint of {what} that can be "
                    "continued; give a new hydra.run.dir=..."
                )
            self.start = int(resumed["iteration"])
            run.resume = FitResume(
                self.start, task.fitted_from_state(resumed["model"]), dict(resumed["fit_state"])
            )
            self.model: FittedModel = run.resume.model
            self.state: dict[str, Any] = run.resume.state
            self._validated = any(k.startswith("val/") for k in resumed["history"][0])
        self._reports: Iterator[FitReport] = iter(task.fit_steps(run))

    @property
    def has_validation(self) -> bool:
        """Whether the fit reports validation metrics (known from its first report)."""
        return bool(self._validated)

    def _next(self, t: int) -> dict[str, float]:
        report = next(self._reports)
        if report.t != t:
            raise RuntimeError(f"the task's fit reported iteration {report.t} where the loop is at {t}")
        self.model, self.state = report.model, report.state
        if self._validated is None:
            self._validated = any(k.startswith("val/") for k in report.row)
        return dict(report.row)

    def initial(self) -> dict[str, float]:
        return self._next(0)

    def step(self, t: int) -> dict[str, float]:
        return self._next(t)

    def validate(self, t: int, row: dict[str, float]) -> None:
        """Nothing to add: the task's fit reports its validation metrics with every iteration."""

    def checkpoint(self) -> dict[str, Any]:
        task_state = state_of(self.task)
        return {
            "fitted_by": "task",
            "model": self.model.state_dict(),
            "fit_state": self.state,
            **({"task_state": task_state} if task_state is not None else {}),
        }
