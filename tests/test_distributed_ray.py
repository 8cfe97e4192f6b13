"""trainer.backend=ray (docs/scale.md): a Ray run on a local 2-worker cluster equals the local run, its checkpoint
predicts through the local application path, resume works, and a worker killed mid-iteration is replaced with
its shard recomputed and the run unchanged.

Values are compared to 1e-9 relative, not bitwise: shards sum and multiply sub-matrices, which may round
differently from the whole (and navigation's loss field used to come from OpenCV's float32 distance transform).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from navigation_example import EXAMPLE, TASK, WholeTask, assert_same_history, make_task

from learch_torch.apps.common import load_trained
from learch_torch.core.cost_function import Standardizer
from learch_torch.core.example import take_shard
from learch_torch.core.learners.functional_gradient import (
    AdditiveLearch,
    ExponentiatedLearch,
    FunctionalGradientLearch,
)
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.task import examples_shard
from learch_torch.core.trainer import Trainer
from learch_torch.distributed import assign_blocks, combine_metrics, fit_ray, require_ray

pytestmark = pytest.mark.xdist_group("ray")  # one Ray cluster at a time under pytest -n

CONFIG = {"task": TASK, "learner": "exp_learch", "regressor": "mlp_small", "seed": 0}
ITERATIONS = 4


def make_learner():
    return ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30), novelty=0.0)


def trainer(ckdir: Path | str, iterations: int = ITERATIONS, resume: bool = False) -> Trainer:
    return Trainer(iterations=iterations, checkpoint_dir=str(ckdir), progress=False, resume=resume, seed=0)


@pytest.fixture(scope="module")
def pool(ray_cluster):
    from learch_torch.distributed import RayPool

    p = RayPool(TASK, workers=2)
    yield p
    p.close()


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    torch.manual_seed(0)
    task = make_task()
    ckdir = tmp_path_factory.mktemp("local") / "checkpoints"
    result = trainer(ckdir).fit(
        make_learner(), task.examples("train"), task.examples("val"), hooks=task, config=CONFIG
    )
    return result, ckdir


# ---------------------------------------------------------------------------------------------- no cluster
def test_unsupported_learners_get_one_line():
    class Custom(FunctionalGradientLearch):
        def update(self, model, data):  # an update the backend cannot see into
            return super().update(model, data)

    with pytest.raises(ValueError, match=r"does not know how to shard the learner Custom"):
        fit_ray(trainer(""), Custom(), TASK)


def test_missing_ray_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"pip install -e '\.\[ray\]' in the checkout"):
        require_ray()


def test_blocks_are_assigned_in_contiguous_balanced_runs():
    owner = assign_blocks([1, 1, 1, 1, 1, 1, 1, 1], 3)
    assert np.all(np.diff(owner) >= 0) and set(owner.tolist()) == {0, 1, 2}
    assert np.bincount(owner).max() - np.bincount(owner).min() <= 1
    assert assign_blocks([5.0], 4).tolist() == [0]
    task = make_task()
    train = task.examples("train")
    ids = np.concatenate([take_shard(train, s, 2).ids for s in range(2)])
    assert ids.tolist() == list(range(len(train)))  # every example in exactly one shard, in order


@pytest.mark.parametrize("num_shards", [1, 2, 3, 7])
def test_navigation_builds_only_its_shard_and_equals_the_sliced_split(num_shards, monkeypatch):
    task = make_task()
    whole = task.examples("train")
    built = []
    featurize = task.featurize
    monkeypatch.setattr(task, "featurize", lambda image: built.append(1) or featurize(image))
    seen = []
    for s in range(num_shards):
        built.clear()
        got = examples_shard(task, "train", s, num_shards)
        ref = examples_shard(WholeTask(make_task()), "train", s, num_shards)  # the fallback
        assert len(built) == len(ref.blocks)  # only the shard's images were featurised
        assert got.ids.tolist() == ref.ids.tolist() and got.blocks.tolist() == ref.blocks.tolist()
        assert (got.total_examples, got.total_blocks) == (len(whole), len(whole.blocks))
        for a, b in zip(got.examples, ref.examples, strict=True):
            assert a.name == b.name and torch.equal(a.features, b.features)
            np.testing.assert_array_equal(a.demo.indices, b.demo.indices)
            np.testing.assert_allclose(a.loss, b.loss, rtol=1e-6)
        assert got.examples.block_of.tolist() == ref.examples.block_of.tolist()
        seen += got.ids.tolist()
    assert seen == list(range(len(whole)))
    with pytest.raises(ValueError, match=r"shard index must be in \[0, 2\), got 2"):
        task.examples_shard("train", 2, 2)


def test_metrics_combine_as_the_task_would():
    records = [{"a": 1.0, "median_b": 1.0}, {"a": 2.0, "median_b": 5.0}, {"median_b": 2.0}]
    assert combine_metrics(records) == {"a": 1.5, "median_b": 2.0}


# ---------------------------------------------------------------------------------------------- on Ray
def test_standardizer_from_shard_moments_equals_the_local_fit(pool):
    ref = Standardizer.fit(make_task().examples("train").blocks)
    got = pool.fit_standardizer()
    assert torch.equal(got.mean, ref.mean) and torch.equal(got.std, ref.std)


def test_ray_run_equals_local_run_and_its_checkpoint_predicts_locally(pool, local_run, tmp_path):
    local, local_ck = local_run
    result = fit_ray(
        trainer(tmp_path / "ck"), make_learner(), TASK, hooks=make_task(), config=CONFIG, pool=pool
    )
    assert_same_history(local.history, result.history)
    assert result.best["iteration"] == local.best["iteration"]
    assert result.history[-1]["ray/bytes_in"] > 0 and result.history[-1]["ray/bytes_out"] > 0
    feats = make_task().examples("val").blocks[0]
    np.testing.assert_allclose(result.model.score(feats).numpy(), local.model.score(feats).numpy(), rtol=1e-9)

    image = sorted((EXAMPLE / "val").glob("*.png"))[0]
    path = json.loads(image.with_suffix(".json").read_text())["paths"][0]
    query = {"image": str(image), "start": path[0], "goal": path[-1]}
    answers = []
    for ck in (tmp_path / "ck" / "best.pt", local_ck / "best.pt"):
        trained = load_trained(str(ck))
        answers.append(trained.task.predict(trained.model, query).answer)
    assert answers[0]["path"] == answers[1]["path"]
    assert answers[0]["cost"] == pytest.approx(answers[1]["cost"], rel=1e-9)


def test_resumed_ray_run_equals_the_uninterrupted_local_run(pool, local_run, tmp_path):
    local, _ = local_run
    fit_ray(
        trainer(tmp_path, iterations=2), make_learner(), TASK, hooks=make_task(), config=CONFIG, pool=pool
    )
    result = fit_ray(
        trainer(tmp_path, resume=True), make_learner(), TASK, hooks=make_task(), config=CONFIG, pool=pool
    )
    assert_same_history(local.history, result.history)


def test_a_worker_killed_mid_iteration_is_replaced_and_the_run_is_unchanged(pool, local_run, tmp_path):
    local, _ = local_run
    before = pool.infos[0]["pid"]
    replacements = pool.replacements

    def kill(t, method, p):
        if t == 2 and method == "iterate":
            p.ray.kill(p.actors[0], no_restart=True)  # its iterate call is in flight

    result = fit_ray(
        trainer(tmp_path), make_learner(), TASK, hooks=make_task(), config=CONFIG, pool=pool, fault=kill
    )
    assert pool.replacements == replacements + 1
    assert pool.infos[0]["pid"] != before  # a new worker process rebuilt shard 0
    assert_same_history(local.history, result.history)


def test_a_replacement_that_dies_while_it_rebuilds_is_replaced_again(pool, local_run, tmp_path):
    """Shard 0's worker is killed during iterate and its first replacement while it rebuilds the shard: three
    replacements are promised per call, so the run goes on, unchanged (this ended in an ActorDiedError from
    the replacement itself before)."""
    local, _ = local_run
    replacements = pool.replacements

    def kill(t, method, p):
        if t == 2 and method == "iterate" and p.replacements == replacements:
            p.ray.kill(p.actors[0], no_restart=True)

    def kill_rebuild(shard, p):
        if p.replacements == replacements + 1:  # the first replacement, before it has built its shard
            p.ray.kill(p.actors[shard], no_restart=True)

    pool.on_spawn = kill_rebuild
    try:
        result = fit_ray(
            trainer(tmp_path), make_learner(), TASK, hooks=make_task(), config=CONFIG, pool=pool, fault=kill
        )
    finally:
        pool.on_spawn = None
    assert pool.replacements == replacements + 2
    assert_same_history(local.history, result.history)


def test_deaths_past_the_limit_are_one_line(pool, tmp_path):
    from learch_torch.distributed import WorkerLostError

    def kill(t, method, p):
        if t == 1 and method == "iterate":
            p.ray.kill(p.actors[1], no_restart=True)

    def kill_rebuild(shard, p):
        p.ray.kill(p.actors[shard], no_restart=True)  # every replacement dies

    pool.on_spawn = kill_rebuild
    try:
        with pytest.raises(
            WorkerLostError, match=r"^the Ray workers of shard 1 died 4 times during iterate"
        ) as err:
            fit_ray(
                trainer(tmp_path),
                make_learner(),
                TASK,
                hooks=make_task(),
                config=CONFIG,
                pool=pool,
                fault=kill,
            )
    finally:
        pool.on_spawn = None
    assert "\n" not in str(err.value) and isinstance(
        err.value, OSError
    )  # the CLI prints OSErrors in one line
    pool.call("info")  # the pool recovers for the next test: shard 1 gets a live worker again


def test_additive_learch_runs_on_ray_as_locally(pool, tmp_path):
    task = make_task()

    def learner():
        return AdditiveLearch(
            regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30),
            min_cost=1e-3,
            step_size=StepSize("sqrt", 1.0),
        )

    local = trainer("", 2).fit(learner(), task.examples("train"), task.examples("val"), hooks=task)
    result = fit_ray(trainer("", 2), learner(), TASK, hooks=make_task(), pool=pool)
    assert_same_history(local.history, result.history)


def test_learch_train_with_the_ray_backend_refuses_no_workers_in_one_line(tmp_path):
    """A bad worker count is one line before any cluster starts (a whole ``learch-train trainer.backend=ray``
    run is tests/test_scale_feature_cache.py's and docs/scale.md's)."""
    pytest.importorskip("ray", reason="trainer.backend=ray needs the ray extra (pip install ray)")
    from helpers import run_script

    common = [f"task.data.root={EXAMPLE}", "trainer.backend=ray", "logger=none"]
    bad = run_script(
        "train.py", *common, "trainer.ray.workers=0", f"hydra.run.dir={tmp_path / 'b'}", check=False
    )
    assert bad.returncode == 2 and "trainer.ray.workers must be a positive integer, got 0" in bad.stderr
    assert "Traceback" not in bad.stderr
