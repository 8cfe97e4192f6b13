"""The one fit loop (learch_torch.engine): selection by monitor and mode against a brute-force scan, patience,
checkpoints and resume of a toy Fittable, one schema for both checkpoint families, and the trainer facade's
refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import two_terrain_examples

from learch_torch.core import Trainer
from learch_torch.core.learners import ExponentiatedLearch
from learch_torch.core.step_sizes import SubgradientStep
from learch_torch.engine import LoopSettings, Selection, fit_loop, resume_checkpoint, select
from learch_torch.io.checkpoint import VERSION, load_checkpoint
from learch_torch.io.tensorboard import NullLogger

GOLDEN = Path(__file__).resolve().parent / "golden" / "data" / "checkpoint"


class Countdown:
    """A toy Fittable: its 'model' is a number that steps along a fixed list of validation values."""

    family = "learch"

    def __init__(self, values: list[float], resumed: dict | None = None) -> None:
        self.values, self.start, self.model = values, 0, 0
        if resumed is not None:
            self.start = self.model = int(resumed["model"])

    @property
    def has_validation(self) -> bool:
        return True

    def initial(self) -> dict[str, float]:
        return {"val/score": self.values[0]}

    def step(self, t: int) -> dict[str, float]:
        self.model = t
        return {"train/objective": float(-t)}

    def validate(self, t: int, row: dict[str, float]) -> None:
        row["val/score"] = self.values[t]

    def checkpoint(self) -> dict:
        return {"model": self.model}


@pytest.mark.parametrize("mode", ["min", "max"])
def test_the_loop_keeps_the_iterate_a_brute_force_scan_selects(tmp_path, mode):
    rng = np.random.default_rng(4)
    values = [float(v) for v in rng.normal(size=12)]
    settings = LoopSettings(iterations=11, monitor="val/score", mode=mode, checkpoint_dir=tmp_path)
    out = fit_loop(Countdown(values), settings, config={"seed": 0}, logger=NullLogger())
    pick = int(np.argmin(values) if mode == "min" else np.argmax(values))
    assert out.best["iteration"] == pick == select(out.history, "val/score", mode)["iteration"]
    best = load_checkpoint(tmp_path / "best.pt")
    assert best["iteration"] == pick and best["model"] == pick and best["version"] == VERSION
    assert load_checkpoint(tmp_path / "last.pt")["iteration"] == 11
    with pytest.raises(ValueError, match="trainer.mode must be min .* got 'up'"):
        Selection(mode="up")


def test_patience_stops_after_that_many_validations_without_improvement(tmp_path):
    values = [5.0, 4.0, 3.0, 3.5, 3.2, 3.1, 1.0, 0.5]  # best at 2, then three worse ones
    settings = LoopSettings(iterations=7, monitor="val/score", patience=3, checkpoint_dir=tmp_path)
    out = fit_loop(Countdown(values), settings, config={}, logger=NullLogger())
    assert out.stopped_early and out.iterations == 5 and out.best["iteration"] == 2
    assert load_checkpoint(tmp_path / "last.pt")["iteration"] == 5  # written on the early stop


def test_a_resumed_loop_continues_history_best_and_bad_as_one_uninterrupted_run(tmp_path):
    values = [5.0, 4.0, 3.0, 3.5, 3.2, 2.0, 2.5, 2.1]
    whole = fit_loop(Countdown(values), LoopSettings(7, monitor="val/score"), config={}, logger=NullLogger())
    first = LoopSettings(4, monitor="val/score", checkpoint_dir=tmp_path)
    fit_loop(Countdown(values), first, config={"seed": 1}, logger=NullLogger())
    again = LoopSettings(7, monitor="val/score", checkpoint_dir=tmp_path, resume=True)
    ck = resume_checkpoint(again, {"seed": 1})
    assert ck is not None and ck["bad"] == 2
    out = fit_loop(Countdown(values, ck), again, config={"seed": 1}, logger=NullLogger(), resumed=ck)
    assert out.history == whole.history and out.best == whole.best
    with pytest.raises(
        ValueError, match=r"was trained with other settings: seed is 1 in the checkpoint, 2 in this run"
    ):
        resume_checkpoint(again, {"seed": 2})


def test_old_checkpoints_of_both_families_are_read_in_the_current_schema():
    """The golden checkpoints were written by format version 1 (before the fit loop): they load as version 2,
    with their family and a bad count."""
    for name, family in (("navigation_exp_learch.pt", "learch"), ("pedestrian_iohc.pt", "task")):
        raw = torch.load(GOLDEN / name, weights_only=True)
        assert raw["version"] == 1 and "family" not in raw
        ck = load_checkpoint(GOLDEN / name)
        assert ck["version"] == VERSION and ck["family"] == family and "bad" in ck


def test_a_ray_trainer_refuses_to_train_locally_without_a_word():
    examples, _ = two_terrain_examples(n=2)
    with pytest.raises(ValueError, match=r"Trainer\(backend='ray'\).fit trains on examples in this process"):
        Trainer(iterations=1, backend="ray", checkpoint_dir="").fit(
            ExponentiatedLearch(novelty=0.0), examples
        )


def test_task_fitted_models_honour_patience_and_max_mode(tmp_path):
    """The Gibbs fit in the same loop: patience stops it (it was ignored before), and a monitor where higher
    is better (val/next_step_accuracy) selects the iterate a brute-force scan of the history selects."""
    from test_pedestrian import tiny_root

    from learch_torch.tasks.pedestrian import PedestrianTask

    task = PedestrianTask(model="gibbs", data={"root": str(tiny_root(tmp_path))}, samples=5)
    trainer = Trainer(
        iterations=12,
        monitor="val/next_step_accuracy",
        mode="max",
        patience=2,
        checkpoint_dir=str(tmp_path / "ck"),
        torch_threads=1,
    )
    out = trainer.fit_task(task, config={"seed": 0})
    acc = [row["val/next_step_accuracy"] for row in out.history]
    assert out.best["iteration"] == int(np.argmax(acc))
    assert out.stopped_early and out.iterations < 12  # on this seed the accuracy stalls after iteration 1
    assert all(
        a <= out.best["val/next_step_accuracy"] for a in acc[-2:]
    )  # two validations without a better one
    ck = load_checkpoint(tmp_path / "ck" / "best.pt")
    assert ck["family"] == "task" and ck["iteration"] == out.best["iteration"]


class CountingPlanner:
    """A grid planner that counts its plans and takes at least ``pause`` seconds for each (no batch method, so
    ``plan_many`` calls it one by one)."""

    def __init__(self, inner, pause: float, calls: list) -> None:
        self.inner, self.pause, self.calls = inner, pause, calls
        self.num_elements = inner.num_elements

    def plan(self, costs):
        import time

        self.calls.append(1)
        time.sleep(self.pause)
        return self.inner.plan(costs)


def test_plans_inside_a_learner_step_count_as_planning_not_fitting():
    """MmpBoost re-plans inside its step (inner_iterations + 1 plans per example and stage): the planning
    clock moves that time from time/fitting to time/planning. Lower bounds only: each plan sleeps 10 ms."""
    from learch_torch.core.learners import MmpBoost

    examples, _ = two_terrain_examples(n=2, size=8)
    calls: list = []
    pause = 0.01
    for ex in examples:
        ex.planner = CountingPlanner(ex.planner, pause, calls)
    trainer = Trainer(iterations=1, checkpoint_dir="", train_metrics=False, progress=False, torch_threads=1)
    row = trainer.fit(MmpBoost(inner_iterations=2, step_size=SubgradientStep(alpha0=0.1)), examples).history[
        -1
    ]
    assert len(calls) > 2 * len(examples)  # the step planned beyond the two loss-augmented plans
    assert row["time/planning"] >= pause * len(calls)
    assert row["time/fitting"] >= 0.0
