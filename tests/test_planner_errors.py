"""Every bad input to the grid planner gets a clear error, never a crash or a hang."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from learch_torch.planning import NoPathError, PlanProblem, astar, astar_batch, cost_to_go


@pytest.mark.parametrize(
    ("costs", "match"),
    [
        (np.ones(5), "2-D"),
        (np.ones((2, 2, 2)), "2-D"),
        (np.ones((0, 3)), "empty"),
        (np.array([[1.0, np.nan], [1.0, 1.0]]), r"costs\[0, 1\] is NaN"),
        (np.array([[1.0, 1.0], [0.0, 1.0]]), r"costs\[1, 0\] is 0.0"),
        (np.array([[1.0, 1.0], [1.0, -2.0]]), r"costs\[1, 1\] is -2.0"),
        (np.array([[1.0, -np.inf], [1.0, 1.0]]), r"costs\[0, 1\]"),
    ],
)
def test_bad_costs(costs, match):
    with pytest.raises(ValueError, match=match):
        astar(costs, (0, 0), (0, 0))


def test_bad_dtype():
    with pytest.raises(TypeError, match="real-valued"):
        astar(np.ones((2, 2), dtype=bool), (0, 0), (1, 1))
    with pytest.raises(TypeError, match="real-valued"):
        astar(np.array([["a", "b"]]), (0, 0), (0, 1))


@pytest.mark.parametrize(
    ("start", "goal", "err", "match"),
    [
        ((5, 0), (1, 1), ValueError, r"start \(5, 0\) lies outside"),
        ((0, 0), (1, -1), ValueError, r"goal \(1, -1\) lies outside"),
        ((0,), (1, 1), ValueError, "pair"),
        ((0.5, 0), (1, 1), TypeError, "integers"),
        ((0, 0), (2, 2), ValueError, r"goal \(2, 2\) is on a blocked cell"),
        ((2, 2), (0, 0), ValueError, r"start \(2, 2\) is on a blocked cell"),
    ],
)
def test_bad_ends(start, goal, err, match):
    costs = np.ones((3, 3))
    costs[2, 2] = np.inf
    with pytest.raises(err, match=match):
        astar(costs, start, goal)


def test_bad_options():
    costs = np.ones((3, 3))
    with pytest.raises(ValueError, match="connectivity must be 4 or 8"):
        astar(costs, (0, 0), (1, 1), connectivity=6)
    with pytest.raises(ValueError, match="heuristic must be"):
        astar(costs, (0, 0), (1, 1), heuristic="manhattan-ish")
    with pytest.raises(ValueError, match="heuristic must have shape"):
        astar(costs, (0, 0), (1, 1), heuristic=np.ones((2, 2)))
    with pytest.raises(ValueError, match="finite and >= 0"):
        astar(costs, (0, 0), (1, 1), heuristic=np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="weight must be finite"):
        astar(costs, (0, 0), (1, 1), weight=-1.0)
    with pytest.raises(ValueError, match="threads"):
        astar_batch([(costs, (0, 0), (1, 1))], threads=0)
    with pytest.raises(TypeError, match="problem 0"):
        astar_batch([costs])
    with pytest.raises(ValueError, match=r"problem 1: costs\[0, 0\] is NaN"):
        astar_batch([PlanProblem(costs, (0, 0), (1, 1)), (np.full((2, 2), np.nan), (0, 0), (1, 1))])
    with pytest.raises(ValueError, match="goal"):
        cost_to_go(costs, (3, 3))


def test_unreachable_goal():
    costs = np.ones((5, 5))
    costs[2, :] = np.inf
    with pytest.raises(NoPathError, match=r"no path from \(0, 0\) to \(4, 4\)"):
        astar(costs, (0, 0), (4, 4))


def test_non_contiguous_input_is_handled():
    costs = np.asfortranarray(np.random.default_rng(0).uniform(1, 2, (20, 30)))
    view = costs[::2, ::3]
    assert astar(view, (0, 0), (9, 9)).cost == pytest.approx(
        astar(np.ascontiguousarray(view), (0, 0), (9, 9)).cost
    )


@given(
    hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=1, max_dims=3, max_side=6),
        elements=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(1.0)),
    ),
    st.tuples(st.integers(-2, 7), st.integers(-2, 7)),
    st.tuples(st.integers(-2, 7), st.integers(-2, 7)),
)
def test_arbitrary_input_never_crashes(costs, start, goal):
    try:
        res = astar(costs, start, goal)
    except (ValueError, TypeError, NoPathError):
        return
    assert np.isfinite(res.cost)
