"""Learners on small problems with known answers, the regressor, the score cache and resumable training."""

import os

import numpy as np
import pytest
import torch
from helpers import two_terrain_examples

from learch_torch.core import (
    AdditiveLearch,
    CostFunction,
    ExponentiatedLearch,
    MLPEnsemble,
    MLPEnsembleRegressor,
    ScoreCache,
    Standardizer,
    StepSize,
    Trainer,
)
from learch_torch.core.impulses import ImpulseSet
from learch_torch.io.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from learch_torch.tasks.navigation import NavigationTask


def small_regressor(**kw):
    return MLPEnsembleRegressor(members=4, hidden=6, steps=60, max_samples=512, **kw)


def terrain_costs(model, ex):
    c = model.costs(ex.features).numpy().reshape(ex.info["shape"])
    t = ex.info["terrain"]
    return c[t == 0].mean(), c[t == 1].mean()


@pytest.mark.parametrize("factory", [ExponentiatedLearch, AdditiveLearch])
def test_toy_two_terrain_learner_makes_demonstrated_terrain_cheaper(factory):
    examples, _ = two_terrain_examples(n=4)
    learner = factory(regressor=small_regressor(), step_size=StepSize("sqrt", 0.5))
    result = Trainer(iterations=8, checkpoint_dir="", progress=False, train_metrics=False).fit(
        learner, examples
    )
    a, b = terrain_costs(result.model, examples[0])
    assert a < 0.7 * b, f"terrain A (on the demonstrations) should become cheaper: A={a:.3f} B={b:.3f}"
    obj = [r["train/objective"] for r in result.history if "train/objective" in r]
    assert all(o >= -1e-9 for o in obj), "Eq. 6.1 is non-negative"
    assert obj[-1] < 0.5 * obj[0], f"the objective should fall: {obj}"


def test_learned_paths_follow_the_cheap_band_on_held_out_maps():
    train, _ = two_terrain_examples(n=4, seed=0)
    test, _ = two_terrain_examples(n=3, seed=9)
    task = NavigationTask()  # only its metrics are used
    learner = ExponentiatedLearch(regressor=small_regressor(), step_size=StepSize("sqrt", 0.5), novelty=0.0)
    result = Trainer(iterations=8, checkpoint_dir="", progress=False).fit(learner, train, test, hooks=task)
    assert result.history[0]["val/cost_ratio"] > 1.2  # uniform costs: straight line across terrain B
    assert result.history[-1]["val/cost_ratio"] < 1.05
    assert result.history[-1]["val/path_match"] > 0.9


def test_ensemble_forward_equals_mean_of_members():
    torch.manual_seed(0)
    net = MLPEnsemble(5, members=3, hidden=4)
    net.reset(torch.Generator().manual_seed(1))
    x = torch.randn(20, 5)
    per = net.members_forward(x.expand(3, 20, 5))
    torch.testing.assert_close(net(x), per.mean(0))
    # Member 1 alone, by hand.
    h = torch.sigmoid(x @ net.w1[1] + net.b1[1])
    torch.testing.assert_close(per[1], h @ net.w2[1] + net.b2[1])


def test_regressor_fits_a_separable_impulse_set():
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(400, 3, generator=gen)
    y = torch.where(x[:, 0] > 0, 1.0, -1.0)
    data = ImpulseSet(x, y, torch.rand(400, generator=gen) + 0.5, np.zeros(400, np.int64), np.arange(400))
    fn, loss = MLPEnsembleRegressor(members=4, hidden=8, steps=200, lr=0.05).fit(data, gen)
    assert loss < 0.3
    assert (torch.sign(fn(x)) == y).float().mean() > 0.95
    # The generator is the only randomness: the same seed gives the same function.
    reg = MLPEnsembleRegressor(members=2, hidden=3, steps=5)
    a, _ = reg.fit(data, torch.Generator().manual_seed(7))
    b, _ = reg.fit(data, torch.Generator().manual_seed(7))
    torch.testing.assert_close(a(x), b(x))


def test_regressor_rejects_bad_settings():
    with pytest.raises(ValueError, match="members"):
        MLPEnsembleRegressor(members=0)
    with pytest.raises(ValueError, match="schedule"):
        StepSize("cubic")
    assert (
        StepSize("linear", 2.0)(4) == 0.5
        and StepSize("sqrt", 2.0)(4) == 1.0
        and StepSize("constant", 2.0)(9) == 2.0
    )


def test_standardizer_and_constant_columns():
    blocks = [torch.tensor([[1.0, 5.0, 1.0], [3.0, 7.0, 1.0]]), torch.tensor([[5.0, 9.0, 1.0]])]
    s = Standardizer.fit(blocks)
    z = s(torch.cat(blocks))
    torch.testing.assert_close(z[:, :2].mean(0), torch.zeros(2))
    torch.testing.assert_close(z[:, 2], torch.ones(3))  # a constant column stays the bias


def test_score_cache_equals_replay_and_model_round_trips():
    examples, _ = two_terrain_examples(n=2)
    learner = ExponentiatedLearch(
        regressor=small_regressor(), step_size=StepSize("constant", 0.3), novelty=0.0
    )
    res = Trainer(iterations=4, checkpoint_dir="", progress=False, train_metrics=False).fit(learner, examples)
    model = res.model
    assert len(model.terms) == 4
    cache = ScoreCache(CostFunction(model.standardizer), [examples[0].features])
    for term in model.terms:
        cache.model.terms.append(term)
        cache.advance(term)
    torch.testing.assert_close(cache.score(0), model.score(examples[0].features))
    again = CostFunction.from_state_dict(model.state_dict())
    torch.testing.assert_close(again.costs(examples[1].features), model.costs(examples[1].features))


def test_resume_equals_uninterrupted(tmp_path):
    examples, _ = two_terrain_examples(n=3)
    val, _ = two_terrain_examples(n=2, seed=5)
    task = NavigationTask()

    def run(iterations, folder, resume=False):
        learner = ExponentiatedLearch(
            regressor=small_regressor(), step_size=StepSize("sqrt", 0.5), novelty=0.0
        )
        trainer = Trainer(
            iterations=iterations, checkpoint_dir=str(folder), progress=False, resume=resume, seed=3
        )
        return trainer.fit(learner, examples, val, hooks=task, config={"seed": 3})

    full = run(6, tmp_path / "full")
    run(3, tmp_path / "part")
    resumed = run(6, tmp_path / "part", resume=True)
    drop = ("time/",)
    for a, b in zip(full.history, resumed.history, strict=True):
        assert {k: v for k, v in a.items() if not k.startswith(drop)} == {
            k: v for k, v in b.items() if not k.startswith(drop)
        }
    last = load_checkpoint(tmp_path / "part" / "last.pt")
    assert last["iteration"] == 6 and len(last["model"]["terms"]) == 6


def test_save_every_writes_last_pt_on_its_multiples_and_a_run_killed_between_resumes_from_it(tmp_path):
    examples, _ = two_terrain_examples(n=3)
    val, _ = two_terrain_examples(n=2, seed=5)
    task = NavigationTask()

    def run(folder, resume=False, kill_at=None):
        def on_iteration(t, row):
            if t == kill_at:
                raise KeyboardInterrupt

        learner = ExponentiatedLearch(
            regressor=small_regressor(), step_size=StepSize("sqrt", 0.5), novelty=0.0
        )
        trainer = Trainer(
            iterations=7, checkpoint_dir=str(folder), progress=False, resume=resume, seed=3, save_every=3
        )
        return trainer.fit(learner, examples, val, hooks=task, config={"seed": 3}, on_iteration=on_iteration)

    full = run(tmp_path / "full")
    assert (
        load_checkpoint(tmp_path / "full" / "last.pt")["iteration"] == 7
    )  # the last iteration, not a multiple
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "part", kill_at=5)
    assert load_checkpoint(tmp_path / "part" / "last.pt")["iteration"] == 3
    resumed = run(tmp_path / "part", resume=True)
    drop = ("time/",)
    for a, b in zip(full.history, resumed.history, strict=True):
        assert {k: v for k, v in a.items() if not k.startswith(drop)} == {
            k: v for k, v in b.items() if not k.startswith(drop)
        }
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match=f"trainer.save_every must be a positive integer, got {bad!r}"):
            Trainer(save_every=bad)


def test_resume_with_other_config_is_refused(tmp_path):
    examples, _ = two_terrain_examples(n=2)
    learner = ExponentiatedLearch(regressor=small_regressor(), novelty=0.0)
    Trainer(iterations=1, checkpoint_dir=str(tmp_path), progress=False).fit(
        learner, examples, config={"seed": 1}
    )
    with pytest.raises(ValueError, match="other settings: seed is 1 in the checkpoint, 2 in this run"):
        Trainer(iterations=2, checkpoint_dir=str(tmp_path), progress=False, resume=True).fit(
            learner, examples, config={"seed": 2}
        )


def test_checkpoint_errors(tmp_path):
    good = save_checkpoint(tmp_path / "ok.pt", {"config": {}, "model": {}, "iteration": 1})
    assert load_checkpoint(good)["iteration"] == 1
    raw = good.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        load_checkpoint(tmp_path / "trunc.pt")
    (tmp_path / "garbage.pt").write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        load_checkpoint(tmp_path / "garbage.pt")
    (tmp_path / "empty.pt").write_bytes(b"")
    with pytest.raises(CheckpointError, match="empty"):
        load_checkpoint(tmp_path / "empty.pt")
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")
    torch.save({"hello": 1}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a learch-torch checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    torch.save({"format": "learch-torch-checkpoint", "version": 99}, tmp_path / "future.pt")
    with pytest.raises(CheckpointError, match="version 99"):
        load_checkpoint(tmp_path / "future.pt")
    assert not list(tmp_path.glob(".*.tmp")), "no temporary files left behind"


def test_a_monitor_that_is_not_a_validation_metric_is_refused():
    examples, _ = two_terrain_examples(n=2)
    val, _ = two_terrain_examples(n=1, seed=5)
    learner = ExponentiatedLearch(regressor=small_regressor(), novelty=0.0)
    trainer = Trainer(iterations=1, monitor="val/bogus", checkpoint_dir="", progress=False)
    with pytest.raises(
        ValueError, match=r"trainer.monitor=val/bogus is not a validation metric.*val/objective"
    ):
        trainer.fit(learner, examples, val, hooks=NavigationTask())


def test_an_interrupt_during_a_checkpoint_write_takes_effect_after_it(tmp_path, monkeypatch):
    """SIGTERM (the CLI's handler raises KeyboardInterrupt) while torch.save writes: the checkpoint is completed and
    renamed, no temporary file stays, and the interrupt is raised after the write (not inside torch's writer,
    where it aborted the process)."""
    import signal

    import learch_torch.io.checkpoint as ck

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    real_save = torch.save

    def save_with_a_signal(obj, f, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)  # delivered to this (main) thread before the next bytecode
        real_save(obj, f, *args, **kwargs)

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        monkeypatch.setattr(ck.torch, "save", save_with_a_signal)
        with pytest.raises(KeyboardInterrupt):
            save_checkpoint(tmp_path / "last.pt", {"config": {}, "model": {}, "iteration": 3})
        assert signal.getsignal(signal.SIGTERM) is interrupt  # the handler is put back
    finally:
        signal.signal(signal.SIGTERM, previous)
    monkeypatch.undo()
    assert load_checkpoint(tmp_path / "last.pt")["iteration"] == 3
    assert [p.name for p in tmp_path.iterdir()] == ["last.pt"]
