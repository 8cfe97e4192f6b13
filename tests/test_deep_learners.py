"""The parametric deep learners (maximum-entropy deep IRL, direct MMP, blackbox differentiation): each one's
gradient with respect to the network's weights against an independent oracle (finite differences of the soft
NLL solved by dense linear algebra; of the MMP objective and of the blackbox interpolation with the plans found
by enumerating every path of a 3x3 grid), and each lowers its own training loss on a tiny navigation world."""

import copy
import functools

import numpy as np
import pytest
import torch
from soft_oracles import dense_oracle, enumerate_paths

from learch_torch.core import Trainer
from learch_torch.core.conv import CNNRegressor
from learch_torch.core.cost_function import Standardizer
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.learners.base import IterationInput
from learch_torch.core.learners.parametric import Blackbox, DirectMMP, MaxEntDeep, soft_planner
from learch_torch.core.objective import loss_augment
from learch_torch.planning import GridPathPlanner, visitation_from_path
from learch_torch.planning.elements import ArgminPlanner, Visitation
from learch_torch.planning.soft_elements import floor_bound
from learch_torch.tasks.navigation import NavigationTask

TINY = {"generated": {"num_train": 3, "num_val": 1, "num_test": 1, "size": 24, "paths_per_map": 2, "seed": 5}}


def grid_examples(side, paths, seed=0):
    """Examples on one random (side x side, 3 bands) map: each (start, goal, demonstrated path)."""
    rng = np.random.default_rng(seed)
    block = torch.from_numpy(rng.normal(size=(side * side, 3)))
    examples = []
    for k, path in enumerate(paths):
        path = np.asarray(path)
        loss = 0.3 * rng.random(side * side)
        loss[path[:, 0] * side + path[:, 1]] = 0.0
        planner = GridPathPlanner((side, side), tuple(path[0]), tuple(path[-1]))
        demo = visitation_from_path(path, side)
        examples.append(Example(block, demo, loss, planner, f"e{k}", grid_shape=(side, side)))
    return ExampleSet.of(examples)


def learner_and_model(cls, examples, **kwargs):
    """A learner with a double-precision network of random (nonzero) weights, and its model."""
    learner = cls(regressor=CNNRegressor(width=3, depth=2, receptive_field=3), steps=1, **kwargs)
    model = learner.init_model(Standardizer.fit(examples.blocks))
    gen = torch.Generator().manual_seed(3)
    learner.setup(model, examples, gen)
    net = learner.net.double()
    with torch.no_grad():
        net.weights[-1].copy_(0.5 * torch.randn(net.weights[-1].shape, generator=gen).double())
        net.biases[-1].fill_(0.2)
    learner._start(net)
    return learner, model


@torch.no_grad()
def scores_of(net, model, examples):
    x = model.standardizer(examples.blocks[0].float()).double().T.reshape(3, *examples.shapes[0])
    return net.evaluate_map(x).double()


def learner_gradient(learner, model, examples):
    """The gradient the learner's step applies (its update leaves it in .grad) and the net before the step."""
    before = copy.deepcopy(learner.net)
    scores = examples.split([scores_of(learner.net, model, examples)])
    costs = [model.costs_from_score(s).numpy() for s in scores]
    aug = [
        p.planner.plan(loss_augment(c, p.loss, learner.loss_floor))
        for p, c in zip(examples, costs, strict=True)
    ]
    data = IterationInput(1, examples, scores, aug, torch.Generator())
    learner.update(model, data)
    return before, [p.grad.clone() for p in learner.net.parameters()]


def check_against_central_differences(before, grads, objective, eps, rtol, atol=1e-9):
    """A few weights of every layer: d objective / d w by central differences against the learner's gradient."""
    rng = np.random.default_rng(1)
    checked = 0
    for n, (p, g) in enumerate(zip(before.parameters(), grads, strict=True)):
        flat = p.detach().reshape(-1)
        for j in rng.choice(flat.numel(), size=min(3, flat.numel()), replace=False):
            values = []
            for sign in (1.0, -1.0):
                net = copy.deepcopy(before)
                with torch.no_grad():
                    list(net.parameters())[n].view(-1)[j] += sign * eps
                values.append(objective(net))
            fd = (values[0] - values[1]) / (2 * eps)
            assert np.isclose(float(g.reshape(-1)[j]), fd, rtol=rtol, atol=atol), (
                n,
                j,
                float(g.reshape(-1)[j]),
                fd,
            )
            checked += 1
    assert checked >= 6


def test_maxent_deep_gradient_is_the_central_difference_of_the_soft_nll():
    paths = [
        [(0, 0), (1, 1), (2, 2), (3, 3), (4, 4), (5, 5)],
        [(5, 0), (4, 0), (3, 1), (2, 2), (1, 3), (0, 4)],
    ]
    ex = grid_examples(6, paths)
    learner, model = learner_and_model(MaxEntDeep, ex, temperature=0.5, solver="log")
    assert model.link == "exp_floor" and np.isclose(model.min_cost, 1.25 * floor_bound(8) * 0.5)
    t = learner.temperature

    def nll(net):  # (mu . c - V_T(c)) / T per demonstration, V by the dense path-sum equations
        c = model.costs_from_score(scores_of(net, model, ex)).numpy()
        total = 0.0
        for e in ex:
            d0 = np.zeros((6, 6))
            d0[e.planner.start] = 1.0
            v = dense_oracle(c.reshape(6, 6), e.planner.goal, t, d0)[0][e.planner.start]
            total += (e.demo.dot(c) - v) / t / e.demo.total
        return total / len(ex)

    before, grads = learner_gradient(learner, model, ex)
    check_against_central_differences(before, grads, nll, eps=1e-6, rtol=1e-5)


@functools.lru_cache(maxsize=8)
def path_weights(start, goal):
    """(P, 9) per-cell weights of every path of up to 8 steps between two cells of a 3x3 grid (a path's cost
    is its weights . costs)."""
    return np.stack([p[2] for p in enumerate_paths(np.ones((3, 3)), start, goal, max_steps=8)])


def brute_force_plan(costs, start, goal):
    """The cheapest path of a 3x3 grid by enumerating every path of up to 8 steps: (cost, (9,) weights)."""
    weights = path_weights(start, goal)
    values = weights @ costs
    return float(values.min()), weights[int(values.argmin())]


def test_direct_mmp_gradient_is_the_central_difference_of_the_mmp_objective():
    ex = grid_examples(3, [[(0, 0), (1, 0), (2, 1), (2, 2)], [(0, 2), (1, 1), (2, 0)]], seed=2)
    learner, model = learner_and_model(DirectMMP, ex, normalize="none")

    def mmp(net):  # mu . c - min over every path of (c - l) . v, the minimum by enumeration
        c = model.costs_from_score(scores_of(net, model, ex)).numpy()
        total = 0.0
        for e in ex:
            aug = loss_augment(c, e.loss, learner.loss_floor)
            total += e.demo.dot(c) - brute_force_plan(aug, e.planner.start, e.planner.goal)[0]
        return total / len(ex)

    assert mmp(learner.net) > 0  # the demonstrations are not yet optimal: a nonzero subgradient
    before, grads = learner_gradient(learner, model, ex)
    check_against_central_differences(before, grads, mmp, eps=1e-7, rtol=1e-6)


def test_blackbox_gradient_is_that_of_the_interpolated_loss_by_brute_force():
    ex = grid_examples(3, [[(0, 0), (1, 0), (2, 1), (2, 2)], [(0, 2), (1, 2), (2, 1), (2, 0)]], seed=4)
    lam = 0.7
    learner, model = learner_and_model(Blackbox, ex, interpolation=lam, normalize="none")

    def interpolated(net):
        """f_lambda(c) = L(v_lambda) - (c . v - c . v_lambda) / lambda (Vlastelica et al. Eq. 5), both plans by
        enumeration, v_lambda planned on c' = max(c + lambda (1 - 2 y*), floor)."""
        c = model.costs_from_score(scores_of(net, model, ex)).detach().numpy()
        total = 0.0
        for e in ex:
            y = np.zeros(9)
            y[e.demo.indices] = 1.0
            v = brute_force_plan(c, e.planner.start, e.planner.goal)[1]
            w = np.maximum(c + lam * (1 - 2 * y), learner.loss_floor)
            v_lam = brute_force_plan(w, e.planner.start, e.planner.goal)[1]
            total += ((1 - 2 * y) @ v_lam + y.sum()) - (c @ v - c @ v_lam) / lam
        return total / len(ex)

    c0 = model.costs_from_score(scores_of(learner.net, model, ex)).detach().numpy()
    e0 = ex[0]
    v0 = brute_force_plan(c0, e0.planner.start, e0.planner.goal)[1]
    assert not np.allclose(v0, e0.demo.dense(9))  # the planned path is not the demonstration's
    before, grads = learner_gradient(learner, model, ex)
    assert max(float(g.abs().max()) for g in grads) > 0
    check_against_central_differences(before, grads, interpolated, eps=1e-7, rtol=1e-6)


@pytest.mark.parametrize("cls", [MaxEntDeep, DirectMMP, Blackbox])
def test_each_learner_lowers_its_training_loss_on_a_tiny_world(cls, one_torch_thread):
    task = NavigationTask(data=TINY, features="pixels")
    learner = cls(regressor=CNNRegressor(width=6), steps=5, lr=0.02)
    result = Trainer(iterations=4, checkpoint_dir="", progress=False).fit(
        learner, task.examples("train"), task.examples("val"), hooks=task
    )
    key = f"fit/{learner.loss_name}"
    losses = [row[key] for row in result.history if key in row]
    assert len(losses) == 4 and all(np.isfinite(losses)), losses
    assert losses[-1] < 0.8 * losses[0], losses
    assert all(np.isfinite(row["val/objective"]) for row in result.history)
    assert len(result.model.terms) == 1  # one network, replaced every iteration


def test_maxent_deep_divergence_is_one_line_and_the_default_floor_rules_it_out():
    ex = grid_examples(6, [[(0, 0), (1, 1), (2, 2), (3, 3)]])
    learner = MaxEntDeep(
        regressor=CNNRegressor(width=2, depth=2, receptive_field=3), temperature=2.0, min_cost=0.1
    )
    costs = [np.full(36, 0.5)]
    with pytest.raises(
        ValueError, match=r"learner=maxent_deep: .*too small for temperature T=2.*min_cost >= 3\.55"
    ):
        learner.cell_gradients(ex, costs, None)
    learner = MaxEntDeep(regressor=CNNRegressor(width=2, depth=2, receptive_field=3), temperature=2.0)
    loss, grads = learner.cell_gradients(ex, [costs[0] * 0 + learner.cost_floor], None)  # the smallest costs
    assert np.isfinite(loss) and np.all(np.isfinite(grads[0]))


def test_bad_settings_and_tasks_are_refused_in_one_line():
    from learch_torch.core.regressors import MLPEnsembleRegressor

    with pytest.raises(
        ValueError, match=r"learner=direct_mmp trains one convolutional network: add regressor=cnn"
    ):
        DirectMMP(regressor=MLPEnsembleRegressor())
    with pytest.raises(ValueError, match=r"learner.temperature must be > 0"):
        MaxEntDeep(temperature=0.0)
    with pytest.raises(ValueError, match=r"learner.interpolation must be > 0"):
        Blackbox(interpolation=-1.0)
    with pytest.raises(ValueError, match=r"learner.steps must be a positive integer"):
        DirectMMP(steps=0)
    with pytest.raises(ValueError, match=r"plans soft paths on grids; .* ArgminPlanner"):
        soft_planner(ArgminPlanner(4), 1.0)
    x = torch.zeros(4, 2)
    argmin = ExampleSet.of([Example(x, Visitation(np.array([0]), np.ones(1)), np.ones(4), ArgminPlanner(4))])
    with pytest.raises(ValueError, match=r"learner=blackbox needs features on an image grid"):
        Trainer(iterations=1, checkpoint_dir="", progress=False).fit(Blackbox(), argmin)


def test_the_ray_backend_refuses_a_parametric_learner_in_one_line():
    from learch_torch.distributed.ray_backend import check_ray_learner

    with pytest.raises(
        ValueError, match=r"trainer.backend=ray does not know how to shard the learner MaxEntDeep"
    ):
        check_ray_learner(MaxEntDeep())
