"""Gibbs / IOHC models (thesis chapter 9) against independent oracles: Dijkstra for the cumulative features,
finite differences through the whole pipeline for the NLL gradient, the telescoped perceptron of Eq. 9.6, an
explicit loop for the soft backup of Algorithm 16, the bounds of Eq. 9.9, and sampling frequencies."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from learch_torch.iohc import (
    GridDemos,
    GridPolicy,
    algorithm15,
    expert_augmentation,
    mass_region,
    momentum_features,
    nll,
    occupancy,
    optimal_path_features,
    perceptron,
    sample_futures,
    soft_backup,
)
from learch_torch.iohc.grid import NEIGHBOURS, action_index, track_histories
from learch_torch.planning import astar, cost_to_go, path_weights


def small_world(seed=0, shape=(9, 11), n_tracks=3):
    """A map with a wall, [0, 1] features and a constant, and tracks that are noisy walks to their goals."""
    rng = np.random.default_rng(seed)
    free = np.ones(shape, bool)
    free[2:7, 5] = False
    F = np.concatenate([rng.uniform(0, 1, shape + (3,)), np.ones(shape + (1,))], axis=-1)
    tracks = []
    for _ in range(n_tracks):
        w = rng.uniform(0.5, 2.0, 4)
        costs = np.where(free, F @ w, np.inf)
        cells = np.argwhere(free)
        s, g = cells[rng.integers(len(cells))], cells[rng.integers(len(cells))]
        while np.abs(s - g).max() < 4:
            g = cells[rng.integers(len(cells))]
        tracks.append((0, astar(costs, tuple(s), tuple(g)).path))
    return GridDemos([F], [free], tracks, lags=(1, 2)), F, free


def test_cumulative_features_price_the_optimal_path_as_dijkstra_does():
    demos, F, free = small_world(1)
    w = np.array([0.7, 1.3, 0.4, 1.0])
    costs = np.where(free, F @ w, np.inf)
    J, Fs = optimal_path_features(costs, F, (8, 10))
    ref = cost_to_go(costs, (8, 10))
    np.testing.assert_allclose(J, ref)
    fin = np.isfinite(ref)
    np.testing.assert_allclose((Fs @ w)[fin], ref[fin], rtol=1e-12)
    # and F* of one cell is the feature sum along its A* path under the geometric edge model
    path = astar(costs, (0, 0), (8, 10)).path
    pw = path_weights(path)
    np.testing.assert_allclose(Fs[0, 0], (pw[:, None] * F[path[:, 0], path[:, 1]]).sum(0), rtol=1e-9)


def test_nll_gradient_matches_finite_differences_through_the_optimal_paths():
    demos, _, _ = small_world(2)
    rng = np.random.default_rng(3)
    w_c, w_v = rng.uniform(0.5, 1.5, 4), rng.uniform(0.2, 1.0, 2)

    def f(wc, wv):
        return float(nll(demos.batch(wc), torch.from_numpy(wv), torch.from_numpy(wc)))

    tc, tv = torch.tensor(w_c, requires_grad=True), torch.tensor(w_v, requires_grad=True)
    nll(demos.batch(w_c), tv, tc).backward()
    eps = 1e-6
    fd_c = [(f(w_c + eps * e, w_v) - f(w_c - eps * e, w_v)) / (2 * eps) for e in np.eye(4)]
    fd_v = [(f(w_c, w_v + eps * e) - f(w_c, w_v - eps * e)) / (2 * eps) for e in np.eye(2)]
    np.testing.assert_allclose(tc.grad.numpy(), fd_c, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(tv.grad.numpy(), fd_v, rtol=1e-5, atol=1e-7)


def test_perceptron_telescopes_to_demo_cost_minus_optimal_cost():
    demos, F, free = small_world(4)
    w = np.array([1.0, 0.5, 2.0, 1.0])
    costs = np.where(free, F @ w, np.inf)
    expected = 0.0
    for _, cells in demos.tracks:
        demo_cost = float((path_weights(cells) * costs[cells[:, 0], cells[:, 1]]).sum())
        expected += demo_cost - cost_to_go(costs, tuple(cells[-1]))[tuple(cells[0])]
    got = float(
        perceptron(demos.batch(w, value=False), torch.zeros(0, dtype=torch.float64), torch.from_numpy(w))
    )
    assert got == pytest.approx(expected, rel=1e-10, abs=1e-9)


def soft_backup_loop(demos, w):
    """Algorithm 16 written out one track and one step at a time (Gibbs model, w_v = 0)."""
    total = 0.0
    for m, cells in demos.tracks:
        costs = demos.costs(m, w)
        J = cost_to_go(costs, tuple(cells[-1]))
        H, W = costs.shape
        j_next = 0.0
        for t in range(len(cells) - 2, -1, -1):
            s = cells[t]
            energies = []
            for d in NEIGHBOURS:
                n = s + d
                if not (0 <= n[0] < H and 0 <= n[1] < W) or not np.isfinite(J[tuple(n)]):
                    continue
                q = np.hypot(*d) * (costs[tuple(s)] + costs[tuple(n)]) / 2
                if (n == cells[t + 1]).all():
                    expert = q + j_next
                    energies.append(expert)
                else:
                    energies.append(q + J[tuple(n)])
            j_t = -np.logaddexp.reduce(-np.array(energies))
            total += expert - j_t
            j_next = j_t
    return total


def test_soft_backup_equals_algorithm_16_step_by_step():
    demos, _, _ = small_world(5)
    w = np.array([0.6, 1.1, 0.9, 0.8])
    got = float(
        soft_backup(demos.batch(w, value=False), torch.zeros(0, dtype=torch.float64), torch.from_numpy(w))
    )
    assert got == pytest.approx(soft_backup_loop(demos, w), rel=1e-10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bounds_of_eq_9_9_hold_for_random_weights(seed):
    demos, _, _ = small_world(seed, n_tracks=4)
    rng = np.random.default_rng(10 + seed)
    zero = torch.zeros(0, dtype=torch.float64)
    for _ in range(5):
        w = np.exp(rng.normal(0, 1, 4))
        b = demos.batch(w, value=False)
        wc = torch.from_numpy(w)
        h, sb, l_, aug = (
            float(fn(b, zero, wc)) for fn in (perceptron, soft_backup, nll, expert_augmentation)
        )
        log_a = float(torch.log(b.valid.sum(1).double()).sum())
        assert h <= sb + 1e-9 <= l_ + 2e-9 <= h + log_a + 3e-9
        assert l_ <= aug + 1e-9


def test_momentum_features_measure_the_turn_against_each_lag():
    cells = np.array([[5, 0], [5, 1], [5, 2], [5, 3]])
    f = momentum_features(track_histories(cells, 2), lags=(1, 2))  # (3, 8, 2)
    east, west, north = action_index(np.array([[0, 1], [0, -1], [-1, 0]]))
    assert f[2, east].tolist() == [0.0, 0.0]  # straight on: no turn
    assert f[2, west].tolist() == [1.0, 1.0]  # U-turn
    assert f[2, north].tolist() == pytest.approx([0.5, 0.5])  # 90 degrees
    assert f[0].max() == 0.0  # no history at the first step


def test_algorithm_15_lowers_the_nll_and_value_features_help_on_smooth_walks():
    demos, _, _ = small_world(6, n_tracks=4)
    g = algorithm15(demos, model="gibbs", iterations=8, step=0.3)
    i = algorithm15(demos, model="iohc", iterations=8, step=0.3)
    assert g.history[-1]["train_nll_per_step"] < g.history[0]["train_nll_per_step"]
    assert i.history[-1]["train_nll_per_step"] < g.history[-1]["train_nll_per_step"]  # A* paths are smooth
    with pytest.raises(ValueError, match="objective must be one of"):
        algorithm15(demos, objective="hinge")


def test_sampled_next_steps_follow_the_policy_and_occupancy_counts_visits():
    demos, F, free = small_world(7)
    costs = np.where(free, F @ np.ones(4), np.inf)
    goal = (8, 10)
    policy = GridPolicy(costs, cost_to_go(costs, goal), goal, 1.0, np.array([0.5, 0.5]), (1, 2))
    obs = np.array([[0, 0], [1, 1]])
    fut = sample_futures(policy, obs, 1, 20000, np.random.default_rng(0))
    from learch_torch.iohc.rollout import history_of

    p = np.exp(policy.log_probs(history_of(obs, 2)[None])[0])
    freq = np.bincount(action_index(fut[:, 1] - fut[:, 0]), minlength=8) / 20000
    np.testing.assert_allclose(freq, p, atol=0.015)
    occ = occupancy(fut, costs.shape)
    assert occ.sum() == pytest.approx(1.0) and occ[1, 1] == 0.0  # one move each, the start not counted
    region = mass_region(np.array([[0.5, 0.3], [0.15, 0.05]]), 0.9)
    assert region.tolist() == [[True, True], [True, False]]
