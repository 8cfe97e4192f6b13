"""The novelty prior (learner.novelty): its distance against brute force, the prior kept through replacing steps
and checkpoints, and a world where only caution about unseen terrain keeps held-out plans off it; the trainer's
thread budget."""

import numpy as np
import pytest
import torch
from learner_problems import grid_example

from learch_torch.core import CostFunction, Example, ScoreCache, Standardizer, Trainer
from learch_torch.core.learners import ExponentiatedLearch, LogLinearLearch
from learch_torch.core.regressors import LinearCombination, NoveltyDistance, fit_novelty, function_state
from learch_torch.core.step_sizes import StepSize
from learch_torch.io.notes import DataNote
from learch_torch.planning import plan_many

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_novelty_is_the_clipped_distance_to_the_nearest_centre_by_brute_force():
    rng = np.random.default_rng(0)
    ref = torch.from_numpy(rng.normal(size=(500, 3)).astype(np.float32))
    nov = fit_novelty(ref, torch.Generator().manual_seed(0), clusters=8, quantile=0.9, cap=2.5)
    centres = nov.centers.numpy().astype(np.float64)
    d_ref = np.sqrt(((ref.numpy()[:, None, :] - centres[None]) ** 2).sum(-1)).min(1)
    assert float(nov.scale) == pytest.approx(np.quantile(d_ref, 0.9), rel=1e-5)
    x = rng.normal(scale=3.0, size=(200, 3)).astype(np.float32)
    d = np.sqrt(((x[:, None, :] - centres[None]) ** 2).sum(-1)).min(1)
    expected = np.clip(d / float(nov.scale) - 1.0, 0.0, 2.5)
    np.testing.assert_allclose(nov(torch.from_numpy(x)).numpy(), expected, atol=1e-5)
    assert (nov(ref) == 0).float().mean() >= 0.9 - 1e-9  # familiar: the reference rows themselves
    with pytest.raises(ValueError, match="quantile must be in"):
        fit_novelty(ref, torch.Generator(), quantile=1.0)
    with pytest.raises(ValueError, match="learner.novelty must be >= 0"):
        ExponentiatedLearch(novelty=-1.0)


def test_the_prior_survives_replacing_steps_the_score_cache_and_a_state_round_trip():
    feats = torch.from_numpy(np.random.default_rng(1).normal(size=(50, 2)).astype(np.float32))
    model = CostFunction(Standardizer.fit([feats]), link="exp")
    nov = fit_novelty(feats[:10], torch.Generator().manual_seed(0), clusters=3)
    model.set_prior(nov, 2.0)
    prior = 2.0 * nov(model.standardizer(feats)).double()
    cache = ScoreCache(model, [feats])
    for k in range(3):  # linear models replace their term (decay 0): the prior must stay
        fn = LinearCombination.of(2, w=torch.tensor([0.3 * k, -0.1]), bias=0.2)
        model.append(fn, 1.0, decay=0.0)
        cache.advance(model.terms[-1])
    lin = model.terms[-1].fn(model.standardizer(feats)).double()
    torch.testing.assert_close(cache.score(0), lin + prior)
    torch.testing.assert_close(model.score(feats), cache.score(0), rtol=0, atol=0)
    bare = ScoreCache(model, [feats], prior=False)  # what a learner training without its prior sees
    torch.testing.assert_close(bare.score(0), lin, rtol=0, atol=1e-12)
    again = CostFunction.from_state_dict(model.state_dict())
    torch.testing.assert_close(again.score(feats), model.score(feats), rtol=0, atol=0)
    assert function_state(again.prior.fn)["kind"] == "NoveltyDistance"
    assert isinstance(again.prior.fn, NoveltyDistance)


def _world(size: int, novel: bool, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(features (size, size, 2): [terrain value, 1], hidden costs): road (0, cost 1) rows and grass (1, cost 3);
    with ``novel``, a wall of swamp (value -2, cost 200) across the middle but for a gap at the bottom, a terrain
    no training map has."""
    rng = np.random.default_rng(seed)
    f = np.ones((size, size), np.float32)
    costs = np.full((size, size), 3.0)
    for r in rng.choice(np.arange(2, size - 2), 2, replace=False):
        f[r, :], costs[r, :] = 0.0, 1.0
    f[:, 3], costs[:, 3] = 0.0, 1.0
    if novel:
        wall = (slice(0, size - 3), slice(size // 2 - 1, size // 2 + 1))
        f[wall], costs[wall] = -2.0, 200.0
    return np.stack([f, np.ones_like(f)], -1), costs


def _examples(n: int, novel: bool, seed: int) -> list[Example]:
    size, out = 16, []
    for i in range(n):
        feats, costs = _world(size, novel, seed + i)
        start, goal = (int(3 * i % 8), 0), (int(5 * i % 8), size - 1)
        out.append(grid_example(feats, costs, start, goal, f"w{i}", costs=costs))
    return out


def _swamp_cells(model: CostFunction, examples: list[Example]) -> int:
    plans = plan_many([e.planner for e in examples], [model.costs(e.features).numpy() for e in examples])
    return sum(
        int((e.info["costs"].ravel()[p.visitation.indices] == 200.0).sum())
        for e, p in zip(examples, plans, strict=True)
    )


def test_only_the_novelty_prior_keeps_held_out_plans_off_terrain_no_demonstration_showed():
    """Log-linear costs increase with the terrain value (grass dearer than road), so they extrapolate to the
    unseen swamp (value -2) as the cheapest terrain of all and every held-out plan wades through it, where the
    expert would walk round; with the prior (features unlike any demonstrated element cost up to e^8 more) no plan enters it."""
    train, test = _examples(6, novel=False, seed=0), _examples(4, novel=True, seed=100)
    assert all(
        (e.info["costs"].ravel()[e.demo.indices] == 200.0).sum() == 0 for e in test
    )  # experts go round
    trainer = Trainer(iterations=10, checkpoint_dir="", progress=False, train_metrics=False)
    plain = trainer.fit(LogLinearLearch(step_size=StepSize("constant", 0.5)), train).model
    cautious = trainer.fit(LogLinearLearch(step_size=StepSize("constant", 0.5), novelty=2.0), train).model
    assert _swamp_cells(plain, test) >= 2 * len(test)  # every plan crosses the 2-cell wall
    assert _swamp_cells(cautious, test) == 0
    grass_road = [plain.costs(torch.tensor([[v, 1.0]])).item() for v in (1.0, 0.0)]
    assert grass_road[0] > grass_road[1]  # the learned ordering on familiar terrain is right in both
    assert cautious.prior is not None and plain.prior is None
    # by default the prior is not seen in training: the learned recursion is the plain run's, term for term
    torch.testing.assert_close(cautious.score_terms(test[0].features), plain.score(test[0].features))
    trained_in = LogLinearLearch(step_size=StepSize("constant", 0.5), novelty=2.0, novelty_in_training=True)
    assert _swamp_cells(trainer.fit(trained_in, train).model, test) == 0


def test_the_trainer_runs_torch_on_its_thread_budget_and_restores_it():
    train = _examples(2, novel=False, seed=0)
    seen = []
    before = torch.get_num_threads()
    Trainer(iterations=1, checkpoint_dir="", progress=False, torch_threads=1).fit(
        ExponentiatedLearch(novelty=0.0),
        train,
        on_iteration=lambda t, row: seen.append(torch.get_num_threads()),
    )
    assert seen == [1] and torch.get_num_threads() == before
    assert Trainer(threads=3, torch_threads=8).torch_thread_count == 3
    with pytest.raises(ValueError, match="trainer.torch_threads must be a positive integer, auto or null"):
        Trainer(torch_threads=0)
    with pytest.raises(ValueError, match="trainer.threads must be a positive integer or null"):
        Trainer(threads=-2)


def test_a_degenerate_prior_is_reported_and_kept_from_collapsing():
    """One demonstrated element per example (grasp) gives as many rows as examples: with K >= n every row was
    its own centre, the familiar radius 0 and every other element at the cap. Fewer centres are used, with a
    note; rows without spread (discrete features) keep the zero radius, with a note."""
    rng = np.random.default_rng(2)
    few = torch.from_numpy(rng.normal(size=(24, 5)).astype(np.float32))
    with pytest.warns(DataNote, match="24 reference rows for 32 centres: using 12"):
        nov = fit_novelty(few, torch.Generator().manual_seed(0), clusters=32)
    assert nov.clusters == 12
    # the radius is the 90% quantile of the rows' distances to their nearest centre, by brute force
    d = torch.cdist(few, nov.centers).min(1).values.double()
    assert (
        float(nov.scale) == pytest.approx(float(torch.quantile(d, 0.9)), rel=1e-6) and float(nov.scale) > 0.1
    )
    held_out = torch.from_numpy(rng.normal(size=(200, 5)).astype(np.float32))
    assert float((nov(held_out) == float(nov.cap)).double().mean()) < 0.5  # not every unseen row at the cap
    same = torch.ones(200, 3)  # discrete features: familiar is equal, and the user is told
    with pytest.warns(DataNote, match=r"no spread \(200 rows, 1 distinct, for 4 centres\)"):
        assert float(fit_novelty(same, torch.Generator().manual_seed(0), clusters=4).scale) == 1e-6
