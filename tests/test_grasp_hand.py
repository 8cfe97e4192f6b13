"""The Barrett hand: fingertips against positions computed by hand from the URDF's published dimensions."""

import math

import numpy as np
import pytest
import torch

from learch_torch.tasks.grasp.hand import BarrettHand

Z_AXIS, RADIAL, PROX, DIST, TIP = 0.0754, 0.050, 0.070, 0.059, None
DROOP, BEND = math.radians(2.46), math.radians(42.46)


@pytest.fixture(scope="module")
def hand():
    return BarrettHand()


def tip_by_hand(spread, theta, finger):
    """Fingertip from the published numbers: knuckle, 0.050 radial, links 0.070 and 0.059 in the finger's plane."""
    if finger == 3:
        base, radial = np.array([0.0, -RADIAL, Z_AXIS]), np.array([0.0, -1.0, 0.0])
    else:
        sx = 1.0 if finger == 1 else -1.0
        radial = np.array([sx * math.sin(spread), math.cos(spread), 0.0])
        base = np.array([sx * 0.025, 0.0, Z_AXIS]) + RADIAL * radial
    z = np.array([0.0, 0.0, 1.0])
    a1 = theta - DROOP  # elevation of the proximal link above the palm plane
    a2 = a1 + BEND + theta / 3
    joint = base + PROX * (math.cos(a1) * radial + math.sin(a1) * z)
    return joint + DIST * (math.cos(a2) * radial + math.sin(a2) * z)


@pytest.mark.parametrize(
    "spread,f1,f2,f3",
    [(0, 0, 0, 0), (0.5, 1.0, 0.3, 2.0), (math.pi / 2, 2.44, 1.2, 0.7), (math.pi, 0.2, 2.0, 1.5)],
)
def test_fingertips_match_hand_computed_positions(hand, spread, f1, f2, f3):
    tips = hand.fingertips(torch.tensor([spread, f1, f2, f3], dtype=torch.float64))
    for k, th in enumerate((f1, f2, f3)):
        np.testing.assert_allclose(tips[k].numpy(), tip_by_hand(spread, th, k + 1), atol=2e-6)


def test_open_hand_fingertip_is_the_published_layout(hand):
    # proximal axis 0.05 out, link 0.070 drooping 2.46 deg, distal 0.059 curled 40 deg up: radius 0.1651, z 0.1103
    tip = hand.fingertips(torch.zeros(4, dtype=torch.float64))[2]
    assert tip[1].item() == pytest.approx(-0.16513, abs=1e-4) and tip[2].item() == pytest.approx(
        0.11032, abs=1e-4
    )


def test_coupling_read_from_the_urdf_mimics(hand):
    q = hand.expand(torch.tensor([0.7, 0.9, 1.2, 1.5], dtype=torch.float64))
    want = dict(zip(hand.joint_names, q.tolist(), strict=True))
    assert want["bh/j21"] == pytest.approx(0.7) and want["bh/j13"] == pytest.approx(0.3)
    assert want["bh/j33"] == pytest.approx(0.5) and hand.upper[1].item() == pytest.approx(2.44)


def test_batch_equals_loop(hand):
    q = torch.rand(5, 3, 4, dtype=torch.float64, generator=torch.Generator().manual_seed(0)) * 2
    batched = hand.points(q)
    for i in range(5):
        for j in range(3):
            torch.testing.assert_close(batched[i, j], hand.points(q[i, j]))
    assert batched.shape == (5, 3, hand.num_points, 3)


def test_bad_actuated_shape(hand):
    with pytest.raises(ValueError, match="last dimension of 4"):
        hand.expand(torch.zeros(3))
