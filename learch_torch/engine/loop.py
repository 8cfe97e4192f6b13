"""The one fit loop: every task, learner family and backend trains through :func:`fit_loop`.

What is fitted is a :class:`Fittable` (a LEARCH run of :class:`~learch_torch.core.trainer.Trainer`, its Ray
variant, or a model its task fits, such as the pedestrian and taxi Gibbs / IOHC models); everything that
happens around its iterations is written here once: resume from ``last.pt`` (the same config keys compared for
every family), iteration 0, validation every ``eval_every``, ``best.pt`` by a monitor and mode
(:class:`~learch_torch.engine.selection.Selection`), early stopping by ``patience``, ``last.pt`` every
``save_every`` (atomic; one checkpoint schema, :mod:`learch_torch.io.checkpoint`), TensorBoard scalars, the
progress bar and a per-iteration callback.

Per iteration t = start + 1 .. T: ``row = run.step(t)``; when validated (``t % eval_every == 0`` or t = T)
``run.validate(t, row)`` adds the ``val/`` keys and the selection is offered the row (a new best writes
``best.pt``); without validation data the newest model is the best one. The row joins the history, goes to the
logger, and ``last.pt`` is written when due (and when the run stops early).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from learch_torch.engine.records import RunRecords
from learch_torch.engine.selection import Selection
from learch_torch.io.checkpoint import load_checkpoint

RESUME_MUST_MATCH = ("task", "learner", "regressor", "seed")
"""Config keys a resumed run must share with its checkpoint, whatever the family."""


class Fittable(Protocol):
    """One run of one model, as the loop drives it.

    Attributes:
        start: the last completed iteration (0 for a new run; a resumed run's checkpoint iteration).
        family: the checkpoint family (``learch`` or ``task``, :data:`~learch_torch.io.checkpoint.FAMILIES`).
        has_validation: whether there is validation data (else the newest model is the best).
    """

    start: int
    family: str

    @property
    def has_validation(self) -> bool: ...

    def initial(self) -> dict[str, float]:
        """Iteration 0's metrics (the untrained model; ``val/`` keys when there is validation data)."""
        ...

    def step(self, t: int) -> dict[str, float]:
        """Iteration t: one step of the learner; its metrics (``train/``, ``time/``, the learner's own)."""
        ...

    def validate(self, t: int, row: dict[str, float]) -> None:
        """Add the ``val/`` metrics of the current model to ``row`` (and log pictures)."""
        ...

    def checkpoint(self) -> dict[str, Any]:
        """The family's part of a checkpoint: ``model`` and what resuming needs (RNG, learner, fit state)."""
        ...


@dataclass
class LoopSettings:
    """How the loop runs (``trainer.*`` keys).

    Args:
        iterations: total iterations T.
        eval_every: validate every this many iterations (and at T).
        monitor, mode, patience: the selection rule (:class:`~learch_torch.engine.selection.Selection`).
        save_every: write ``last.pt`` every this many iterations (and at T, and on an early stop).
        checkpoint_dir: where ``last.pt`` and ``best.pt`` go (None: no checkpoints).
        resume: continue from ``checkpoint_dir/last.pt`` when it exists.
        progress: a progress bar on a terminal.
    """

    iterations: int = 30
    eval_every: int = 1
    monitor: str = "val/objective"
    mode: str = "min"
    patience: int | None = None
    save_every: int = 1
    checkpoint_dir: Path | None = None
    resume: bool = False
    progress: bool = True


@dataclass
class LoopResult:
    """The run's metric history (iteration 0 first), the selected row and whether patience stopped it."""

    history: list[dict[str, float]]
    best: dict[str, float]
    iterations: int
    stopped_early: bool = False
    selection: Selection = field(default_factory=Selection)


def config_leaves(node: Any, prefix: str = "") -> dict[str, Any]:
    """Dotted key -> value of every leaf of a nested dict (an empty dict is a leaf)."""
    if isinstance(node, Mapping) and node:
        out: dict[str, Any] = {}
        for k, v in node.items():
            out.update(config_leaves(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: node}


def resume_conflicts(
    saved: Mapping[str, Any], config: Mapping[str, Any], here: str = "in this run"
) -> list[str]:
    """``KEY is A in the checkpoint, B HERE`` for each leaf under :data:`RESUME_MUST_MATCH` where ``config``
    differs from the checkpoint's ``saved`` config (``absent`` where one side lacks the key)."""
    out = []
    for group in RESUME_MUST_MATCH:
        if group not in saved or group not in config:
            continue
        old, new = config_leaves(saved[group], f"{group}."), config_leaves(config[group], f"{group}.")
        for key in sorted(set(old) | set(new)):
            a, b = old.get(key, _ABSENT), new.get(key, _ABSENT)
            if a != b:
                out.append(f"{key} is {_show(a)} in the checkpoint, {_show(b)} {here}")
    return out


_ABSENT = object()


def _show(value: Any) -> str:
    return "absent" if value is _ABSENT else repr(value)


def resume_checkpoint(settings: LoopSettings, config: Mapping[str, Any]) -> dict[str, Any] | None:
    """``last.pt`` to continue from (upgraded to the current schema), or None for a new run.

    Raises:
        ValueError: the checkpoint's config differs under :data:`RESUME_MUST_MATCH`; one line naming each key
            with both values.
    """
    if not settings.resume or settings.checkpoint_dir is None:
        return None
    path = settings.checkpoint_dir / "last.pt"
    if not path.is_file():
        return None
    ck = load_checkpoint(path)
    diff = resume_conflicts(ck["config"], config)
    if diff:
        raise ValueError(
            f"trainer.resume=true but {path} was trained with other settings: {'; '.join(diff)}; resume with the "
            "same task, learner, regressor and seed, or start a new run directory"
        )
    return ck


def fit_loop(
    run: Fittable,
    settings: LoopSettings,
    *,
    config: Mapping[str, Any],
    logger: Any,
    resumed: Mapping[str, Any] | None = None,
    headline: Sequence[str] = (),
    on_iteration: Callable[[int, dict[str, float]], None] | None = None,
) -> LoopResult:
    """Drive ``run`` for iterations ``run.start + 1 .. settings.iterations``.

    Args:
        run: what is fitted (already at ``resumed``'s iteration when resuming).
        settings: the loop's rules.
        config: the resolved run config, saved in every checkpoint.
        logger: scalars sink (``scalars(dict, step)``).
        resumed: the checkpoint ``run`` continues from (its history, best row and bad count go on).
        headline: metric names (no split prefix) shown in the progress bar.
        on_iteration: called with (t, row) after each iteration.

    Raises:
        ValueError: ``settings.monitor`` is not among the initial validation metrics.
    """
    loop = _Loop(run, settings, config, logger, resumed)
    if run.start == 0:
        loop.initial()
    loop.records.start_progress(settings.progress, settings.iterations, headline)
    stopped = False
    for t in range(run.start + 1, settings.iterations + 1):
        row, stopped = loop.iteration(t)
        if on_iteration is not None:
            on_iteration(t, row)
        if stopped:
            break
    loop.records.close()
    history = loop.records.history
    last = int(history[-1]["iteration"]) if history else run.start
    return LoopResult(history, loop.selection.best, last, stopped, loop.selection)


class _Loop:
    """One run's iterations: step the run, validate when due, let the selection judge, hand the row to the
    records (:class:`~learch_torch.engine.records.RunRecords`)."""

    def __init__(
        self,
        run: Fittable,
        settings: LoopSettings,
        config: Mapping[str, Any],
        logger: Any,
        resumed: Mapping[str, Any] | None,
    ) -> None:
        self.run, self.settings = run, settings
        self.selection = Selection(settings.monitor, settings.mode, settings.patience)
        history: list[dict[str, float]] = []
        if resumed is not None:
            history = list(resumed["history"])
            self.selection.best, self.selection.bad = dict(resumed["best"]), int(resumed.get("bad", 0))
        self.records = RunRecords(settings.checkpoint_dir, config, logger, history)

    def state(self) -> dict[str, Any]:
        """The run's part of a checkpoint, with its family and the selection's state."""
        best, bad = self.selection.best, self.selection.bad
        return {"family": self.run.family, "best": best, "bad": bad, **self.run.checkpoint()}

    def initial(self) -> None:
        """Iteration 0: the untrained model's row, saved as both checkpoints."""
        row: dict[str, float] = {"iteration": 0, **self.run.initial()}
        monitor = self.settings.monitor
        if self.run.has_validation and monitor not in row:
            known = sorted(k for k in row if k.startswith("val/"))
            why = (
                " (a policy's path metrics are over the rollouts that reach the goal, and none of the untrained"
                " policy's did: monitor one of these)"
                if "val/rollout_failures" in row
                else ""
            )
            raise ValueError(
                f"trainer.monitor={monitor} is not a validation metric of this task{why}; known: {known}"
            )
        self.selection.best = dict(row)
        self.records.write(row, self.state(), best=True, last=True)

    def iteration(self, t: int) -> tuple[dict[str, float], bool]:
        """Step, validate when due, select, record and save; returns the row and whether to stop."""
        settings, run = self.settings, self.run
        row = {"iteration": t, **run.step(t)}
        validated = run.has_validation and (t % settings.eval_every == 0 or t == settings.iterations)
        if validated:
            run.validate(t, row)
        improved = self.selection.judge(row, validated, run.has_validation)
        state = self.state()  # the run's tensors by reference: written below only when due
        stopped = self.selection.stop
        due = t % settings.save_every == 0 or t == settings.iterations or stopped
        self.records.write(row, state, best=improved or (not run.has_validation and due), last=due)
        return row, stopped
