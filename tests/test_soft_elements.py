"""The soft element planners (grid and graph: MaxEnt value and expected visitation as an ElementPlan) against dense linear algebra
of the path-sum equations, soft_plan itself, finite differences through the trainer's NLL objective, and the
hard planner for the most likely path."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_planner_soft import dense_oracle

from learch_torch.core import (
    Example,
    ExampleSet,
    ExponentiatedLearch,
    MLPEnsembleRegressor,
    NLLObjective,
    Standardizer,
)
from learch_torch.core.evaluation import loss_augmented
from learch_torch.core.learners.base import IterationInput
from learch_torch.planning import (
    astar,
    graph_astar,
    graph_soft_plan,
    plan_many,
    soft_plan,
    visitation_from_path,
)
from learch_torch.planning.soft_elements import SoftGraphPlanner, SoftGridPlanner, SoftPlanDivergedError


def test_value_and_visitation_equal_the_dense_path_sum_solution():
    rng = np.random.default_rng(0)
    costs = rng.uniform(1.0, 3.0, (4, 5))
    costs[1, 2] = np.inf
    free = np.isfinite(costs)
    planner = SoftGridPlanner((4, 5), (0, 0), (3, 4), temperature=0.7, free=free)
    plan = planner.plan(costs[free])
    d0 = np.zeros((4, 5))
    d0[0, 0] = 1.0
    V, _, _, grad = dense_oracle(np.where(free, costs, np.inf), (3, 4), 0.7, d0)
    assert plan.value == pytest.approx(V[0, 0], rel=1e-9)
    np.testing.assert_allclose(plan.visitation.dense(planner.num_elements), grad[free], rtol=1e-7, atol=1e-10)
    assert planner.num_elements == 19


def test_free_mask_equals_blocked_cells_and_matches_soft_plan():
    rng = np.random.default_rng(1)
    costs = rng.uniform(1.0, 4.0, (9, 8))
    costs[2:7, 4] = np.inf
    free = np.isfinite(costs)
    masked = SoftGridPlanner((9, 8), (1, 1), (7, 6), 0.5, free=free).plan(costs[free])
    ref = soft_plan(costs, (1, 1), (7, 6), temperature=0.5)
    assert masked.value == pytest.approx(ref.soft_cost, rel=1e-12)
    np.testing.assert_allclose(masked.visitation.dense(int(free.sum())), ref.cost_gradient[free], rtol=1e-12)
    # the most likely path of exp(-cost / T) is the minimum-cost path
    np.testing.assert_array_equal(masked.path, astar(costs, (1, 1), (7, 6)).path)


def test_batch_equals_one_by_one_and_shared_costs_are_planned_once_each():
    rng = np.random.default_rng(2)
    shape = (12, 10)
    maps = [rng.uniform(1.0, 5.0, shape[0] * shape[1]) for _ in range(3)]
    planners, costs = [], []
    for k in range(9):
        s = (int(rng.integers(12)), int(rng.integers(10)))
        g = (int(rng.integers(12)), int(rng.integers(10)))
        if s == g:
            continue
        planners.append(SoftGridPlanner(shape, s, g, 0.4, connectivity=8 if k % 2 else 4))
        costs.append(maps[k % 3])
    batch = plan_many(planners, costs, threads=2)
    for p, c, b in zip(planners, costs, batch, strict=True):
        one = p.plan(c)
        assert b.value == one.value
        np.testing.assert_array_equal(b.visitation.dense(120), one.visitation.dense(120))
        np.testing.assert_array_equal(b.path, one.path)


def test_objective_is_t_times_the_nll_and_impulses_its_negative_gradient_by_finite_differences(
    one_torch_thread,
):
    rng = np.random.default_rng(3)
    shape, T = (5, 6), 0.5
    feats = torch.from_numpy(rng.normal(size=(30, 3)).astype(np.float32))
    paths = [
        np.array([[0, 0], [1, 1], [1, 2], [2, 3], [3, 4], [4, 5]]),
        np.array([[4, 0], [3, 0], [2, 1], [1, 2]]),
    ]
    examples = ExampleSet.of(
        [
            Example(
                feats,
                visitation_from_path(p, 6),
                np.zeros(30),
                SoftGridPlanner(shape, p[0], p[-1], T),
                f"e{i}",
            )
            for i, p in enumerate(paths)
        ]
    )
    c = rng.uniform(1.0, 3.0, 30)
    obj = NLLObjective(normalize="none")
    plans, terms = loss_augmented(examples, [c, c], obj)

    def nll(cc, ex):
        ref = soft_plan(cc.reshape(shape), tuple(ex.planner.start), tuple(ex.planner.goal), temperature=T)
        return (ex.demo.dot(cc) - ref.soft_cost) / T  # -log P(demo) = (cost(demo) - V(start)) / T

    for ex, term in zip(examples, terms, strict=True):
        assert term == pytest.approx(T * nll(c, ex), rel=1e-10)
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=2, hidden=3, steps=2),
        objective_kind="nll",
        normalize="none",
        novelty=0.0,
    )
    out = learner.update(
        learner.init_model(Standardizer(3)),
        IterationInput(
            1, examples, [torch.from_numpy(np.log(c))] * 2, plans, torch.Generator().manual_seed(0)
        ),
    )
    imp = out.impulses
    eps = 1e-5
    for i, ex in enumerate(examples):
        g = np.zeros(30)
        rows = imp.example == i
        np.add.at(g, imp.element[rows], imp.signed.double().numpy()[rows])
        fd = np.array([(nll(c + eps * e, ex) - nll(c - eps * e, ex)) / (2 * eps) for e in np.eye(30)])
        np.testing.assert_allclose(g, -T * fd, rtol=1e-4, atol=1e-6)


def test_costs_too_small_for_the_temperature_raise_a_clear_error():
    planner = SoftGridPlanner((6, 6), (0, 0), (5, 5), temperature=1.0)
    with pytest.raises(SoftPlanDivergedError, match=r"too small for temperature T=1 .*cost / T > 1.78"):
        planner.plan(np.full(36, 1.0))
    assert np.isfinite(SoftGridPlanner((6, 6), (0, 0), (5, 5), temperature=0.25).plan(np.ones(36)).value)


def test_bad_planner_arguments_are_refused():
    with pytest.raises(ValueError, match="temperature must be finite and > 0"):
        SoftGridPlanner((3, 3), (0, 0), (2, 2), temperature=0.0)
    free = np.ones((3, 3), bool)
    free[2, 2] = False
    with pytest.raises(ValueError, match=r"goal \(2, 2\) is not a free cell"):
        SoftGridPlanner((3, 3), (0, 0), (2, 2), 0.5, free=free)
    with pytest.raises(ValueError, match=r"costs must have shape \(9,\)"):
        SoftGridPlanner((3, 3), (0, 0), (2, 2), 0.5).plan(np.ones(8))


def grid_graph(rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR (indptr, head) of a 4-connected rows x cols grid graph, every edge in both directions."""
    heads = []
    for v in range(rows * cols):
        r, c = divmod(v, cols)
        heads.append(
            [
                (r + dr) * cols + c + dc
                for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
                if 0 <= r + dr < rows and 0 <= c + dc < cols
            ]
        )
    indptr = np.cumsum([0] + [len(h) for h in heads]).astype(np.int64)
    return indptr, np.concatenate(heads).astype(np.int64)


def test_soft_graph_planner_gradient_is_visitation():
    indptr, head = grid_graph(4, 5)
    c = np.random.default_rng(3).uniform(1.0, 3.0, head.size)
    p = SoftGraphPlanner(indptr, head, 0, 19, 0.5)
    plan = p.plan(c)
    assert p.num_elements == head.size
    assert plan.value == graph_soft_plan(indptr, head, c, 0, 19, temperature=0.5).soft_cost
    dense = plan.visitation.dense(head.size)
    for e in np.argsort(-dense)[:3]:
        d = np.zeros_like(c)
        d[e] = 1e-6
        fd = (p.plan(c + d).value - p.plan(c - d).value) / 2e-6
        assert fd == pytest.approx(dense[e], rel=1e-4)
    # the most likely path of exp(-cost / T) is the minimum-cost path
    np.testing.assert_array_equal(plan.path, graph_astar(indptr, head, c, 0, 19).path)
    assert plan.path[0] == 0 and plan.path[-1] == 19


def test_soft_graph_planner_costs_too_small_for_the_temperature_raise_the_one_error():
    indptr, head = grid_graph(4, 4)
    planner = SoftGraphPlanner(indptr, head, 0, 15, temperature=2.0)
    with pytest.raises(
        SoftPlanDivergedError, match=r"too small for task.temperature=2.0: no finite soft value"
    ):
        planner.plan(np.full(head.size, 0.1))
    assert issubclass(SoftPlanDivergedError, ValueError)


def test_soft_grid_planner_solver_option_matches_the_log_solver():
    """``SoftGridPlanner(solver="linear")`` gives the log-space solver's value and visits to 1e-9 relative, alone
    and in a batch that mixes both solvers (answers in the planners' order); an unknown solver is refused."""
    import numpy as np
    import pytest

    from learch_torch.planning.soft_elements import SoftGridPlanner

    rng = np.random.default_rng(4)
    costs = [rng.uniform(1.5, 4.0, 24 * 24) for _ in range(3)]  # cost / T > 1.78: finite
    ends = [((1, 2), (20, 21)), ((22, 3), (2, 19)), ((12, 12), (0, 0))]
    planners = {
        s: [SoftGridPlanner((24, 24), a, b, 0.7, solver=s) for a, b in ends] for s in ("log", "linear")
    }
    log = SoftGridPlanner.plan_batch(planners["log"], costs)
    lin = SoftGridPlanner.plan_batch(planners["linear"], costs)
    mixed = SoftGridPlanner.plan_batch(
        [planners["linear"][0], planners["log"][1], planners["linear"][2]], costs
    )
    for a, b in [*zip(log, lin, strict=True), *zip(log, mixed, strict=True)]:
        assert b.value == pytest.approx(a.value, rel=1e-9)
        dense_a = np.zeros(24 * 24)
        dense_b = np.zeros(24 * 24)
        dense_a[a.visitation.indices] = a.visitation.weights
        dense_b[b.visitation.indices] = b.visitation.weights
        np.testing.assert_allclose(dense_b, dense_a, rtol=0, atol=1e-9 * np.abs(dense_a).max())
    with pytest.raises(ValueError, match="solver must be one of 'active', 'linear', 'log', got 'fast'"):
        SoftGridPlanner((4, 4), (0, 0), (3, 3), 1.0, solver="fast")
