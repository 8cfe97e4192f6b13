"""Out-of-core example sets (issue 14): features built shard by shard, written as .npy and memory-mapped
(:func:`~learch_torch.core.feature_cache.cached_examples`); training on them equals training in memory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from learch_torch.core.feature_cache import cache_bytes, cached_examples
from learch_torch.core.learners.functional_gradient import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.trainer import Trainer
from learch_torch.tasks.navigation import NavigationTask

ROOT = Path(__file__).resolve().parents[1] / "data" / "navigation_example"


def make_task() -> NavigationTask:
    return NavigationTask(data={"root": str(ROOT)}, loss_scale=0.1)


class _Whole:
    """A task without the examples_shard hook (built whole, then spilled)."""

    def __init__(self) -> None:
        self.task = make_task()

    def examples(self, split):
        return self.task.examples(split)


@pytest.mark.parametrize("hook", [True, False])
def test_cached_split_equals_the_in_memory_split(tmp_path, hook):
    ref = make_task().examples("train")
    got = cached_examples(make_task() if hook else _Whole(), "train", tmp_path / "train")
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
    def learner():
        return ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30), novelty=1.0)

    def trainer():
        return Trainer(iterations=2, checkpoint_dir="", progress=False, seed=0)

    task = make_task()
    local = trainer().fit(learner(), task.examples("train"), task.examples("val"), hooks=task)
    cached = make_task()
    train = cached_examples(cached, "train", tmp_path / "train")
    val = cached_examples(cached, "val", tmp_path / "val")
    result = trainer().fit(learner(), train, val, hooks=cached)
    for a, b in zip(local.history, result.history, strict=True):
        for k, v in a.items():
            if not k.startswith("time/"):
                assert b[k] == pytest.approx(v, rel=1e-9, abs=1e-12), (a["iteration"], k)


def test_learch_train_with_the_feature_cache(tmp_path):
    from helpers import run_script

    common = [f"task.data.root={ROOT}", "logger=none", "regressor.members=2", "regressor.steps=10"]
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
    bad = run_script(
        "train.py",
        *common,
        "trainer.backend=ray",
        f"trainer.feature_cache={tmp_path / 'c'}",
        f"hydra.run.dir={tmp_path / 'b'}",
        check=False,
    )
    assert bad.returncode == 2 and "trainer.feature_cache is for trainer.backend=local" in bad.stderr
