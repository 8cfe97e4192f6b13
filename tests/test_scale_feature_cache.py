"""Out-of-core example sets (docs/scale.md): features built shard by shard, written as .npy and memory-mapped
(:func:`~learch_torch.core.feature_cache.cached_examples`); training on them equals training in memory. With the
Ray backend every worker caches its own shard in its own folder (:func:`~learch_torch.core.feature_cache.cached_shard`).
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
import torch
from navigation_example import EXAMPLE, TASK, WholeTask, assert_same_history, make_task

from learch_torch.core.example import take_shard
from learch_torch.core.feature_cache import cache_bytes, cached_examples, cached_shard
from learch_torch.core.learners.functional_gradient import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.task import examples_shard
from learch_torch.core.trainer import Trainer

pytestmark = pytest.mark.xdist_group("ray")  # one Ray cluster at a time under pytest -n


def learner(novelty: float) -> ExponentiatedLearch:
    return ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30), novelty=novelty)


def trainer() -> Trainer:
    return Trainer(iterations=2, checkpoint_dir="", progress=False, seed=0)


def local_run(novelty: float):
    """Two iterations of exp LEARCH on the example's splits in memory."""
    task = make_task()
    return trainer().fit(learner(novelty), task.examples("train"), task.examples("val"), hooks=task)


@pytest.mark.parametrize("hook", [True, False])
def test_cached_split_equals_the_in_memory_split(tmp_path, hook):
    ref = make_task().examples("train")
    got = cached_examples(make_task() if hook else WholeTask(make_task()), "train", tmp_path / "train")
    assert len(got) == len(ref) and len(got.blocks) == len(ref.blocks)
    assert got.block_of.tolist() == ref.block_of.tolist() and got.offsets.tolist() == ref.offsets.tolist()
    for a, b in zip(got.blocks, ref.blocks, strict=True):
        assert torch.equal(a, b)
    for a, b in zip(got, ref, strict=True):
        assert a.name == b.name
        np.testing.assert_allclose(a.loss, b.loss, rtol=1e-6)
        assert isinstance(a.loss.base, np.memmap) or isinstance(a.loss, np.memmap)
    rows = sum(b.shape[0] for b in ref.blocks)
    cells = sum(ex.num_elements for ex in ref)
    assert cache_bytes(tmp_path) == pytest.approx(rows * ref.dim * 4 + cells * 8, rel=0.01)  # + npy headers


def test_training_on_the_cache_equals_training_in_memory(tmp_path):
    local = local_run(novelty=1.0)
    cached = make_task()
    train = cached_examples(cached, "train", tmp_path / "train")
    val = cached_examples(cached, "val", tmp_path / "val")
    result = trainer().fit(learner(1.0), train, val, hooks=cached)
    assert_same_history(local.history, result.history, rel=1e-9, abs=1e-12)


def test_learch_train_with_the_feature_cache(tmp_path):
    from helpers import run_script

    common = [f"task.data.root={EXAMPLE}", "logger=none", "regressor.members=2", "regressor.steps=10"]
    proc = run_script(
        "train.py",
        *common,
        "trainer.iterations=1",
        "trainer.feature_cache=auto",
        f"hydra.run.dir={tmp_path / 'a'}",
    )
    assert "feature cache:" in proc.stdout + proc.stderr
    files = sorted(p.name for p in (tmp_path / "a" / "feature_cache" / "train").glob("*.npy"))
    assert files[:2] == ["block_0000000.npy", "block_0000001.npy"] and len(files) == 12  # 6 maps
    if importlib.util.find_spec("ray") is None:
        return
    run_script(
        "train.py",
        *common,
        "trainer.iterations=1",
        "trainer.backend=ray",
        f"trainer.feature_cache={tmp_path / 'c'}",
        f"hydra.run.dir={tmp_path / 'b'}",
    )
    for s in range(2):  # each of the 2 workers its own folder
        assert list((tmp_path / "c" / f"shard_{s}_of_2" / "train").glob("block_*.npy")), s
    from learch_torch.io.checkpoint import load_checkpoint  # the Ray run's checkpoint, as a local run's

    assert load_checkpoint(tmp_path / "b" / "checkpoints" / "last.pt")["iteration"] == 1


@pytest.mark.parametrize("hook", [True, False])
@pytest.mark.parametrize("num_shards", [1, 2, 3])
def test_cached_shards_partition_the_split_as_the_task_shards_it(tmp_path, hook, num_shards):
    """A worker's cached shard, built as pieces of about one block, holds the blocks and examples of the task's
    own shard (on the shipped example), memory-mapped from its own folder; the shards cover the split once."""
    ref = make_task().examples("train")
    seen: list[int] = []
    for s in range(num_shards):
        task = make_task() if hook else WholeTask(make_task())
        got = cached_shard(task, "train", s, num_shards, tmp_path / f"shard_{s}" / "train")
        want = examples_shard(make_task(), "train", s, num_shards) if hook else take_shard(ref, s, num_shards)
        assert got.ids.tolist() == want.ids.tolist() and got.blocks.tolist() == want.blocks.tolist()
        assert (got.total_examples, got.total_blocks) == (len(ref), len(ref.blocks))
        assert got.examples.block_of.tolist() == want.examples.block_of.tolist()
        assert got.examples.offsets.tolist() == want.examples.offsets.tolist()
        for a, b in zip(got.examples.blocks, want.examples.blocks, strict=True):
            assert torch.equal(a, b)
        files = sorted(p.name for p in (tmp_path / f"shard_{s}" / "train").glob("block_*.npy"))
        assert files == [f"block_{g:07d}.npy" for g in want.blocks.tolist()]
        seen += got.ids.tolist()
    assert sorted(seen) == list(range(len(ref)))
    with pytest.raises(ValueError, match=r"shard index must be in \[0, 2\), got 2"):
        cached_shard(make_task(), "train", 2, 2, tmp_path / "bad")


def test_ray_workers_train_on_their_own_caches_as_locally(ray_cluster, tmp_path):
    """trainer.feature_cache with the Ray backend: each worker memory-maps its shard under PATH/shard_S_of_N/;
    the run equals the local in-memory run."""
    from learch_torch.distributed import RayPool, fit_ray

    local = local_run(novelty=0.0)
    with pytest.raises(ValueError, match=r"trainer.feature_cache=auto needs the run directory"):
        RayPool(TASK, workers=2, feature_cache="auto")
    pool = RayPool(TASK, workers=2, feature_cache=tmp_path / "cache")
    try:
        remote = fit_ray(trainer(), learner(0.0), TASK, hooks=make_task(), pool=pool)
    finally:
        pool.close()
    for s in range(2):
        for split in ("train", "val"):
            assert list((tmp_path / "cache" / f"shard_{s}_of_2" / split).glob("block_*.npy")), (s, split)
    assert_same_history(local.history, remote.history, rel=1e-8, abs=1e-10)
