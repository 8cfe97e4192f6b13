"""Footstep features: quadratic fits against numpy lstsq, rotation invariance, batching and brute-force distances."""

import math

import numpy as np
import pytest
import torch

from learch_torch.tasks.footstep.features import decision_features, feature_names
from learch_torch.tasks.footstep.geometry import Robot, inscribed_radius
from learch_torch.tasks.footstep.maps import feature_maps, quadratic_fit, sample
from learch_torch.tasks.footstep.terrain import TerrainConfig, generate_board

SIGMAS, RADII = (0.01, 0.02, 0.04), (0.02, 0.04)


def test_quadratic_fit_matches_weighted_lstsq_at_a_cell():
    rng = np.random.default_rng(0)
    z = rng.normal(0, 0.01, (30, 40))
    cs, r = 0.01, 3
    params, resid = quadratic_fit(z, r, cs)
    row, col = 14, 21
    off = np.arange(-r, r + 1)
    dy, dx = np.meshgrid(off, off, indexing="ij")
    ux, uy = dx.ravel() * cs, dy.ravel() * cs
    x = np.column_stack([np.ones_like(ux), ux, uy, ux * ux, ux * uy, uy * uy])
    w = np.exp(-(dx.ravel() ** 2 + dy.ravel() ** 2) / (2 * (r / 2) ** 2))
    w /= w.sum()
    target = z[row + dy.ravel(), col + dx.ravel()]
    beta, *_ = np.linalg.lstsq(x * np.sqrt(w)[:, None], target * np.sqrt(w), rcond=None)
    np.testing.assert_allclose(params[:, row, col], beta, rtol=1e-6, atol=1e-9)
    want = math.sqrt(np.sum(w * (target - x @ beta) ** 2))
    assert resid[row, col] == pytest.approx(want, rel=1e-5)


def test_quadratic_fit_is_exact_on_a_quadratic_surface():
    cs = 0.01
    yy, xx = np.mgrid[0:40, 0:40] * cs
    z = 0.02 + 0.3 * xx - 0.1 * yy + 2.0 * xx**2 - 1.5 * xx * yy + 0.5 * yy**2
    params, resid = quadratic_fit(z, 4, cs)
    x0, y0 = 20 * cs, 20 * cs  # the fit at cell (20, 20) is the Taylor expansion about that point
    want = [z[20, 20], 0.3 + 4.0 * x0 - 1.5 * y0, -0.1 - 1.5 * x0 + 1.0 * y0, 2.0, -1.5, 0.5]
    np.testing.assert_allclose(params[:, 20, 20], want, rtol=1e-6, atol=1e-9)
    assert resid[20, 20] < 1e-6


def _decision(robot, rng, n, extent):
    centre = rng.uniform([0.4, 0.4], [extent[0] - 0.4, extent[1] - 0.4], (n, 2))
    heading = rng.uniform(-math.pi, math.pi, n)
    foot = rng.integers(0, 4, n)
    stance = np.stack(
        [robot.initial_stance(c, h, int(f)) for c, h, f in zip(centre, heading, foot, strict=True)]
    )
    stance += rng.normal(0, 0.01, stance.shape)
    return torch.as_tensor(stance), torch.as_tensor(heading), torch.as_tensor(foot)


def _features(heights, stance, heading, foot, robot, cs=0.01):
    maps = torch.from_numpy(feature_maps(heights, cs, SIGMAS, RADII))
    cand = robot.candidates(stance, heading, foot)
    return decision_features(maps, cs, len(SIGMAS), stance, heading, foot, cand), cand


def test_features_are_invariant_to_turning_board_and_robot_together():
    """np.rot90 turns the map by -90 degrees: (x, y) -> (y, X - x), heading -> heading - pi/2."""
    robot = Robot()
    heights = generate_board(np.random.default_rng(3), TerrainConfig(length=1.2, width=1.0)).heights
    rng = np.random.default_rng(4)
    stance, heading, foot = _decision(robot, rng, 3, (1.19, 0.99))
    big_x = (heights.shape[1] - 1) * 0.01
    turned = torch.stack([stance[..., 1], big_x - stance[..., 0]], -1)
    fa, _ = _features(heights, stance, heading, foot, robot)
    fb, _ = _features(np.ascontiguousarray(np.rot90(heights)), turned, heading - math.pi / 2, foot, robot)
    scale = fa.abs().amax(0).clamp_min(1e-6)
    assert float(((fa - fb).abs() / scale).max()) < 1e-3


def test_batched_features_equal_one_decision_at_a_time_and_action_columns_are_brute_force():
    robot = Robot()
    heights = generate_board(np.random.default_rng(5), TerrainConfig(length=1.2, width=1.0)).heights
    stance, heading, foot = _decision(robot, np.random.default_rng(6), 4, (1.19, 0.99))
    fa, cand = _features(heights, stance, heading, foot, robot)
    parts = [
        _features(heights, stance[i : i + 1], heading[i : i + 1], foot[i : i + 1], robot)[0] for i in range(4)
    ]
    torch.testing.assert_close(fa, torch.cat(parts))
    names = feature_names(SIGMAS, RADII)
    assert fa.shape == (4 * 961, len(names)) and fa.dtype == torch.float32
    f = fa.reshape(4, 961, -1)
    i, j = 2, 100
    k = int(foot[i])
    v = cand[i, j]
    want = [float((v - stance[i, (k + m) % 4]).norm()) for m in (1, 2, 3, 0)]
    np.testing.assert_allclose(f[i, j, :4].numpy(), want, rtol=1e-5)
    np.testing.assert_allclose(f[i, j, 4:8].numpy(), np.square(want), rtol=1e-5)
    r = float(inscribed_radius(v, stance[i, (k + 2) % 4], stance[i, (k + 3) % 4]))
    assert float(f[i, j, names.index("exp_neg_radius")]) == pytest.approx(math.exp(-r / 0.03), rel=1e-5)
    assert float(f[i, j, names.index("front_foot")]) == float(k in (1, 3))
    assert torch.all(f[..., -1] == 1)


def test_gaussian_feature_is_relative_to_stance_height_and_sampling_is_bilinear():
    robot = Robot()
    flat = np.full((100, 120), 0.3, np.float32)
    stance, heading, foot = _decision(robot, np.random.default_rng(7), 2, (1.19, 0.99))
    f, _ = _features(flat, stance, heading, foot, robot)
    names = feature_names(SIGMAS, RADII)
    terrain = [names.index(n) for n in names if n.startswith(("gauss", "quad"))]
    assert float(f[:, terrain].abs().max()) < 1e-5  # flat ground: no terrain signal at any height
    ramp = torch.from_numpy(np.tile(np.arange(50, dtype=np.float32) * 0.01, (30, 1)))[None]
    vals, on = sample(ramp, torch.tensor([[0.123, 0.2], [0.6, 0.1]]), 0.01)
    np.testing.assert_allclose(vals[:, 0].numpy(), [0.123, 0.49], atol=1e-6)  # bilinear, edge-clamped
    assert on.tolist() == [True, False]
