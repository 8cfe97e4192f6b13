"""Ferrari-Canny epsilon against known grasps and an independent hull of the same wrenches."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from learch_torch.tasks.grasp.quality import contact_wrenches, ferrari_canny

C = np.zeros(3)


def ring(k, z=0.0):
    a = 2 * np.pi * np.arange(k) / k
    p = np.c_[0.05 * np.cos(a), 0.05 * np.sin(a), np.full(k, z)]
    return p, p / np.linalg.norm(p, axis=1, keepdims=True)


def test_two_antipodal_point_contacts_are_not_force_closure():
    p, n = ring(2)
    assert ferrari_canny(p, n, C, 0.05) == 0.0  # no torque about the line through the contacts


def test_three_contacts_round_a_sphere_are_force_closure():
    p, n = ring(3)
    eps = ferrari_canny(p, n, C, 0.05, mu=0.5)
    assert eps > 0
    assert ferrari_canny(p[[2, 0, 1]], n[[2, 0, 1]], C, 0.05) == pytest.approx(eps)  # order does not matter
    assert ferrari_canny(p, n, C, 0.05, mu=0.2) < eps  # less friction, a smaller wrench hull


def test_epsilon_is_the_distance_from_the_origin_to_the_hull():
    p, n = ring(4)
    w = contact_wrenches(p, n, C, 0.05, 0.5, 8)
    hull = ConvexHull(w)
    dist = np.min(np.abs(hull.equations[:, -1]))  # origin inside: |offset| is its distance to each facet
    assert ferrari_canny(p, n, C, 0.05) == pytest.approx(dist)
    # all contacts on one side (pushing the same way) cannot balance: not force closure
    q, m = ring(18)
    one_side = q[:, 0] > 0.045  # within 26 deg of +x: every pushing force has a -x part
    assert ferrari_canny(q[one_side], m[one_side], C, 0.05) == 0.0
