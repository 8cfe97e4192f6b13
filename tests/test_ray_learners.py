"""Every learner through trainer.backend=ray (docs/scale.md): a Ray run on a local 2-worker cluster equals the local
run of the same learner (2 iterations on the shipped navigation example, same seeds) to floating-point tolerance,
history row by row and the learned scores. The linear learners' steps run on the driver against
:class:`~learch_torch.distributed.ray_backend.ShardedDesign`; exp_learch with its default novelty prior fits the
prior on the driver from the shards' demonstrated rows. The functional bundle keeps its approximators' values
and its cuts on the shards and solves its QP on the driver from their partial sums.

Values are compared to 1e-8 relative, not bitwise: shards sum and multiply sub-matrices, which may round
differently from the whole (and navigation's loss field used to come from OpenCV's float32 distance transform).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest
import torch

from learch_torch.core.cost_function import CostFunction, Term
from learch_torch.core.impulses import build_impulses
from learch_torch.core.learners.base import IterationOutput, ObjectiveSettings
from learch_torch.core.learners.bundle import FunctionalBundle
from learch_torch.core.learners.functional_gradient import ExponentiatedLearch
from learch_torch.core.learners.linear_mmp import LinearMMP
from learch_torch.core.learners.loglinear import LogLinearLearch
from learch_torch.core.learners.mmpboost import MmpBoost
from learch_torch.core.regressors import LinearRegressor, MLPEnsembleRegressor, TreeRegressor
from learch_torch.core.step_sizes import StepSize, SubgradientStep
from learch_torch.core.trainer import Trainer
from learch_torch.distributed import fit_ray
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.xdist_group("ray")  # one Ray cluster at a time under pytest -n

ROOT = Path(__file__).resolve().parents[1] / "data" / "navigation_example"
TASK = {
    "_target_": "learch_torch.tasks.navigation.NavigationTask",
    "data": {"root": str(ROOT)},
    "loss_scale": 0.1,
}


def make_bundle() -> FunctionalBundle:
    # lambda 2: at the shipped 0.5 the first step truncates a fifth of the cells at min_cost and some
    # validation paths tie exactly, so a last-bit difference in the QP's sums may pick the other path of a tie
    return FunctionalBundle(regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30), l2=2.0, prox=0.0)


def make_proximal_bundle() -> FunctionalBundle:
    if "prox" not in FunctionalBundle.__dataclass_fields__:
        pytest.skip("this FunctionalBundle has no proximal term")
    return FunctionalBundle(regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30), l2=2.0, prox=1.0)


LEARNERS = {
    "bundle": make_bundle,
    "bundle_values": lambda: FunctionalBundle(
        regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30), variant="values", l2=50.0, prox=0.0
    ),
    "bundle_proximal": make_proximal_bundle,
    "loglinear": lambda: LogLinearLearch(step_size=StepSize("constant", 0.5)),
    "linear_mmp": lambda: LinearMMP(step_size=SubgradientStep(alpha0=0.1)),
    "linear_mmp_incremental": lambda: LinearMMP(mode="incremental", step_size=SubgradientStep(alpha0=0.1)),
    "mmpboost": lambda: MmpBoost(
        regressor=TreeRegressor(), inner_iterations=3, step_size=SubgradientStep(alpha0=0.1)
    ),
    "exp_learch_novelty": lambda: ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30), novelty=1.0, novelty_clusters=8
    ),
}


def make_task() -> NavigationTask:
    return NavigationTask(data={"root": str(ROOT)}, loss_scale=0.1)


def trainer() -> Trainer:
    return Trainer(iterations=2, checkpoint_dir="", progress=False, seed=0)


@pytest.fixture(scope="module")
def pool():
    ray = pytest.importorskip("ray", reason="trainer.backend=ray needs the ray extra (pip install ray)")
    from learch_torch.distributed import RayPool

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    p = RayPool(TASK, workers=2)
    yield p
    p.close()
    ray.shutdown()


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_ray_run_equals_local_run(name, pool):
    task = make_task()
    torch.manual_seed(0)
    local = trainer().fit(LEARNERS[name](), task.examples("train"), task.examples("val"), hooks=task)
    remote = fit_ray(trainer(), LEARNERS[name](), TASK, hooks=make_task(), pool=pool)
    assert len(local.history) == len(remote.history) == 3
    for a, b in zip(local.history, remote.history, strict=True):
        for k, v in a.items():
            if not k.startswith("time/"):
                assert b[k] == pytest.approx(v, rel=1e-8, abs=1e-10), (name, a["iteration"], k)
    assert remote.history[-1]["ray/bytes_in"] > 0
    feats = task.examples("val").blocks[0]
    torch.testing.assert_close(remote.model.score(feats), local.model.score(feats), rtol=1e-8, atol=1e-10)


@dataclass
class ToyLearner(ObjectiveSettings):
    """A learner written here, not in the library: exponentiated steps along a linear fit to the impulses, with
    a constant step. It trains on Ray through the ShardedLearner seam alone: no backend file knows it."""

    alpha: float = 0.5

    def init_model(self, standardizer):
        return CostFunction(standardizer, link="exp")

    def _step(self, imp, dim, generator):
        if len(imp) == 0:
            return IterationOutput(Term(LinearRegressor().zero(dim), 0.0), {"toy/impulses": 0.0}, imp)
        fn, loss = LinearRegressor().fit(imp, generator)
        return IterationOutput(Term(fn, self.alpha), {"toy/impulses": float(len(imp)), "fit/loss": loss}, imp)

    def update(self, model, data):
        imp = build_impulses(
            data.examples,
            [p.visitation for p in data.aug_plans],
            normalize=self.normalize,
            transform=model.standardizer,
        )
        return self._step(imp, data.examples.dim, data.generator)

    def shard_settings(self, block_rows):
        return {"normalize": self.normalize, "l2": 0.0, "impulses": True, "design": None, "bundle": None}

    def sharded_step(self, model, ctx):
        return self._step(ctx.impulses(), ctx.dim, ctx.generator)


def test_a_learner_defined_in_a_test_trains_on_ray_as_locally(pool):
    task = make_task()
    local = trainer().fit(ToyLearner(), task.examples("train"), task.examples("val"), hooks=task)
    remote = fit_ray(trainer(), ToyLearner(), TASK, hooks=make_task(), pool=pool)
    assert local.history[-1]["toy/impulses"] > 0
    for a, b in zip(local.history, remote.history, strict=True):
        for k, v in a.items():
            if not k.startswith("time/"):
                assert b[k] == pytest.approx(v, rel=1e-8, abs=1e-10), (a["iteration"], k)


def test_linear_mmp_survives_a_worker_killed_during_a_design_question(pool, tmp_path):
    """A worker killed while it answers a ShardedDesign question (its plans of this iteration lost) is replaced;
    the new one replans under the current model and the run equals the local one; resume too."""
    task = make_task()
    local = trainer().fit(
        LinearMMP(step_size=SubgradientStep(alpha0=0.1)),
        task.examples("train"),
        task.examples("val"),
        hooks=task,
    )
    replacements = pool.replacements

    def kill(t, method, p):
        if t == 2 and method == "linear" and p.replacements == replacements:
            p.ray.kill(p.actors[1], no_restart=True)

    remote = fit_ray(
        trainer(),
        LinearMMP(step_size=SubgradientStep(alpha0=0.1)),
        TASK,
        hooks=make_task(),
        pool=pool,
        fault=kill,
    )
    assert pool.replacements == replacements + 1
    first = Trainer(iterations=1, checkpoint_dir=str(tmp_path), progress=False, seed=0)
    fit_ray(first, LinearMMP(step_size=SubgradientStep(alpha0=0.1)), TASK, hooks=make_task(), pool=pool)
    again = Trainer(iterations=2, checkpoint_dir=str(tmp_path), progress=False, seed=0, resume=True)
    resumed = fit_ray(
        again, LinearMMP(step_size=SubgradientStep(alpha0=0.1)), TASK, hooks=make_task(), pool=pool
    )
    for run in (remote, resumed):
        for a, b in zip(local.history, run.history, strict=True):
            for k, v in a.items():
                if not k.startswith("time/"):
                    assert b[k] == pytest.approx(v, rel=1e-8, abs=1e-10), (a["iteration"], k)


def test_bundle_survives_a_killed_worker_and_resumes_from_a_local_checkpoint(pool, tmp_path):
    """The bundle's worker killed while it evaluates the new approximator is replaced: it rebuilds its columns
    from the model's components and its cut parts from the driver's, and the run equals the local one. A Ray run
    resumed from a local run's checkpoint (the same learner state: cuts in global element indices) too."""
    task = make_task()
    local = Trainer(iterations=3, checkpoint_dir="", progress=False, seed=0).fit(
        make_bundle(), task.examples("train"), task.examples("val"), hooks=task
    )
    replacements = pool.replacements

    def kill(t, method, p):
        if t == 2 and method == "bundle_column" and p.replacements == replacements:
            p.ray.kill(p.actors[0], no_restart=True)

    three = Trainer(iterations=3, checkpoint_dir="", progress=False, seed=0)
    remote = fit_ray(three, make_bundle(), TASK, hooks=make_task(), pool=pool, fault=kill)
    assert pool.replacements == replacements + 1
    first = Trainer(iterations=1, checkpoint_dir=str(tmp_path), progress=False, seed=0)
    first.fit(make_bundle(), task.examples("train"), task.examples("val"), hooks=task)
    again = Trainer(iterations=3, checkpoint_dir=str(tmp_path), progress=False, seed=0, resume=True)
    resumed = fit_ray(again, make_bundle(), TASK, hooks=make_task(), pool=pool)
    for run in (remote, resumed):
        assert len(run.history) == len(local.history) == 4
        for a, b in zip(local.history, run.history, strict=True):
            for k, v in a.items():
                if not k.startswith("time/"):
                    assert b[k] == pytest.approx(v, rel=1e-8, abs=1e-10), (a["iteration"], k)


def test_ray_counts_the_shards_replans_as_planning(pool, monkeypatch):
    """MmpBoost re-plans inside its step; on Ray the shards answer those questions (``linear``) and time them
    with the planning clock: the row's time/planning is the iterate's planning plus, per question, the slowest
    shard's re-planning (the shards plan at once), and that time leaves time/fitting."""
    from learch_torch.distributed.ray_backend import _RayRun

    answers: list[list[dict]] = []
    dispatch = _RayRun._dispatch

    def spy(self, method, *args, **kwargs):
        res = dispatch(self, method, *args, **kwargs)
        answers.append([{"method": method, **r} for r in res])
        return res

    monkeypatch.setattr(_RayRun, "_dispatch", spy)
    run = fit_ray(
        Trainer(iterations=1, checkpoint_dir="", progress=False, seed=0),
        LEARNERS["mmpboost"](),
        TASK,
        hooks=make_task(),
        pool=pool,
    )
    row = run.history[-1]
    iterate = [a for a in answers if a[0]["method"] == "iterate"][-1]
    questions = [a for a in answers if a[0]["method"] == "linear"]
    replanned = sum(max(r["planned"] for r in a) for a in questions)
    assert replanned > 0.0  # the inner plans were made on the shards and timed there
    base = max(r["time"]["planning"] for r in iterate)
    assert row["time/planning"] == pytest.approx(base + replanned, rel=1e-12)
