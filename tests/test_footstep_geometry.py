"""Footstep geometry: support triangles against closed forms, the candidate square's placement and snapping."""

import math

import numpy as np
import pytest
import torch

from learch_torch.tasks.footstep.geometry import (
    NOMINAL_FEET,
    Robot,
    inscribed_radius,
    new_hip_distance,
    resulting_support,
    rotation,
)


def t(x):
    return torch.as_tensor(np.asarray(x, dtype=np.float64))


def test_inscribed_radius_matches_closed_forms():
    # right triangle 3-4-5: r = (a + b - c) / 2 = 1; equilateral side s: r = s / (2 sqrt 3)
    assert float(inscribed_radius(t([0, 0]), t([3, 0]), t([0, 4]))) == pytest.approx(1.0)
    s = 0.2
    eq = inscribed_radius(t([0, 0]), t([s, 0]), t([s / 2, s * math.sqrt(3) / 2]))
    assert float(eq) == pytest.approx(s / (2 * math.sqrt(3)))


def test_inscribed_radius_matches_heron_on_random_triangles():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(200, 3, 2))
    got = inscribed_radius(t(p[:, 0]), t(p[:, 1]), t(p[:, 2])).numpy()
    a = np.linalg.norm(p[:, 1] - p[:, 2], axis=1)
    b = np.linalg.norm(p[:, 0] - p[:, 2], axis=1)
    c = np.linalg.norm(p[:, 0] - p[:, 1], axis=1)
    half = (a + b + c) / 2
    area = np.sqrt(np.maximum(half * (half - a) * (half - b) * (half - c), 0))
    np.testing.assert_allclose(got, area / half, rtol=1e-9, atol=1e-12)
    assert float(inscribed_radius(t([0, 0]), t([1, 1]), t([2, 2]))) == pytest.approx(0.0, abs=1e-12)


def test_candidates_form_a_31_by_31_square_centred_on_the_nominal_target():
    robot = Robot()
    stance = t(robot.initial_stance(np.array([1.0, 0.7]), 0.3, 2))[None]
    heading, foot = t([0.3]), torch.tensor([2])
    cand = robot.candidates(stance, heading, foot)[0]
    assert cand.shape == (961, 2)
    np.testing.assert_allclose(
        cand.mean(0).numpy(), robot.nominal_target(stance, heading, foot)[0].numpy(), atol=1e-12
    )
    np.testing.assert_allclose(cand[480].numpy(), cand.mean(0).numpy(), atol=1e-12)  # centre candidate
    grid = cand.reshape(31, 31, 2)
    step_fwd = (grid[1:, :] - grid[:-1, :]).norm(dim=-1)
    step_left = (grid[:, 1:] - grid[:, :-1]).norm(dim=-1)
    np.testing.assert_allclose(step_fwd.numpy(), 0.01, atol=1e-12)
    np.testing.assert_allclose(step_left.numpy(), 0.01, atol=1e-12)
    fwd = (grid[1, 0] - grid[0, 0]).numpy() / 0.01  # the first axis points along the heading
    np.testing.assert_allclose(fwd, [math.cos(0.3), math.sin(0.3)], atol=1e-12)


@pytest.mark.parametrize("phi", [0.7, -2.0, math.pi])
def test_candidate_placement_is_rotation_invariant(phi):
    """Turning the stance and heading about any point turns the candidates with them, element by element."""
    robot = Robot()
    rng = np.random.default_rng(1)
    stance = robot.initial_stance(np.array([0.8, 0.6]), 0.2, 1) + rng.normal(0, 0.01, (4, 2))
    pivot = np.array([0.3, -0.4])
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    turned = (stance - pivot) @ rot.T + pivot
    a = robot.candidates(t(stance)[None], t([0.2]), torch.tensor([1]))[0].numpy()
    b = robot.candidates(t(turned)[None], t([0.2 + phi]), torch.tensor([1]))[0].numpy()
    np.testing.assert_allclose(b, (a - pivot) @ rot.T + pivot, atol=1e-12)
    ra = resulting_support(t(stance)[None], torch.tensor([1]), t(a)[None])
    rb = resulting_support(t(turned)[None], torch.tensor([1]), t(b)[None])
    np.testing.assert_allclose(ra.numpy(), rb.numpy(), atol=1e-12)
    ha = new_hip_distance(robot, t(stance)[None], t([0.2]), torch.tensor([1]), t(a)[None])
    hb = new_hip_distance(robot, t(turned)[None], t([0.2 + phi]), torch.tensor([1]), t(b)[None])
    np.testing.assert_allclose(ha.numpy(), hb.numpy(), atol=1e-12)


def test_snap_finds_the_nearest_candidate_by_brute_force():
    robot = Robot()
    rng = np.random.default_rng(2)
    stance = t(
        np.stack([robot.initial_stance(rng.uniform(0, 2, 2), rng.uniform(-3, 3), k % 4) for k in range(50)])
    )
    heading = t(rng.uniform(-3, 3, 50))
    foot = torch.as_tensor(rng.integers(0, 4, 50))
    cand = robot.candidates(stance, heading, foot)
    body = t(rng.uniform(-0.15, 0.15, (50, 1, 2)))  # inside the square in the body frame
    point = robot.nominal_target(stance, heading, foot) + (body @ rotation(heading).transpose(1, 2))[:, 0]
    idx, dist, inside = robot.snap(stance, heading, foot, point)
    brute = (cand - point[:, None]).norm(dim=-1)
    assert torch.equal(idx, brute.argmin(1)) and bool(inside.all())
    np.testing.assert_allclose(dist.numpy(), brute.min(1).values.numpy(), atol=1e-12)
    assert float(dist.max()) <= 0.01 * math.sqrt(2) / 2 + 1e-12
    far = robot.nominal_target(stance, heading, foot) + t([0.3, 0.0])
    assert not bool(robot.snap(stance, heading, foot, far)[2].any())


def test_nominal_stance_is_littledog_sized_and_support_radius_is_positive():
    feet = np.array(NOMINAL_FEET)
    assert np.ptp(feet[:, 0]) == pytest.approx(0.202) and np.ptp(feet[:, 1]) == pytest.approx(0.148)
    robot = Robot()
    stance = t(robot.initial_stance(np.zeros(2), 0.0, 0))[None]
    target = robot.nominal_target(stance, t([0.0]), torch.tensor([0]))
    r = resulting_support(stance, torch.tensor([0]), target[:, None])
    assert 0.03 < float(r) < 0.07
    assert float(new_hip_distance(robot, stance, t([0.0]), torch.tensor([0]), target[:, None])) < 0.114
    np.testing.assert_allclose(rotation(t([math.pi / 2]))[0].numpy(), [[0, -1], [1, 0]], atol=1e-12)
