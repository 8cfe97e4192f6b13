"""The closed-form segment-to-box distance of the dense check, against independent oracles and the former search."""

import numpy as np
import pytest
import torch
from scipy.optimize import linprog

from learch_torch.chomp import ArmRobot, DenseCollisionChecker, household_scene
from learch_torch.chomp.families import LAYOUTS, layout
from learch_torch.chomp.scene import segment_box_distance

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _box_sdf(x: np.ndarray, h: np.ndarray) -> np.ndarray:
    q = np.abs(x) - h
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)


def _sampled_then_refined(p: np.ndarray, d: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Oracle: the signed distance sampled at 2001 points of each segment, then 200 golden-section steps in the
    bracket of the best sample (the function is convex along the segment, so the bracket holds its minimum)."""
    t = np.linspace(0, 1, 2001)
    f = _box_sdf(p[:, None] + t[None, :, None] * d[:, None], h[:, None])
    k = f.argmin(1)
    lo, hi = t[np.maximum(k - 1, 0)], t[np.minimum(k + 1, 2000)]
    g = (np.sqrt(5) - 1) / 2
    for _ in range(200):
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        left = _box_sdf(p + x1[:, None] * d, h) <= _box_sdf(p + x2[:, None] * d, h)
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
    return np.minimum(_box_sdf(p + lo[:, None] * d, h), f.min(1))


def _inside_lp(p: np.ndarray, d: np.ndarray, h: np.ndarray) -> float:
    """Oracle for a segment entering the box: min s subject to +-(p_i + t d_i) - h_i <= s, t in [0, 1] (an LP)."""
    A = np.array([[sg * d[i], -1.0] for i in range(3) for sg in (1.0, -1.0)])
    b = np.array([h[i] - sg * p[i] for i in range(3) for sg in (1.0, -1.0)])
    res = linprog([0.0, 1.0], A_ub=A, b_ub=b, bounds=[(0, 1), (None, None)], method="highs")
    return float(res.fun)


def _random_pairs(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments and boxes in the box frame, with the special cases spelled out."""
    rng = np.random.default_rng(seed)
    h = rng.uniform(0.02, 0.5, (n, 3))
    p = rng.uniform(-1, 1, (n, 3))
    d = rng.uniform(-1, 1, (n, 3))
    s = n // 8
    d[:s] = 0  # zero-length segments (points)
    d[s : 2 * s, 0] = 0  # parallel to a pair of faces
    d[2 * s : 3 * s, :2] = 0  # parallel to four edges
    p[3 * s : 4 * s] = rng.uniform(-0.9, 0.9, (s, 3)) * h[3 * s : 4 * s]  # starting inside
    p[4 * s : 5 * s, 2], d[4 * s : 5 * s, 2] = h[4 * s : 5 * s, 2], 0  # sliding on the top face's plane
    p[5 * s : 6 * s] = rng.uniform(-0.3, 0.3, (s, 3)) * h[5 * s : 6 * s]  # right through the box
    d[5 * s : 6 * s] = -2 * p[5 * s : 6 * s] + rng.normal(0, 1e-3, (s, 3))
    p[6 * s : 7 * s, :2] = rng.uniform(-0.5, 0.5, (s, 2)) * h[6 * s : 7 * s, :2]  # grazing the top face
    p[6 * s : 7 * s, 2] = h[6 * s : 7 * s, 2] + 1e-4
    d[6 * s : 7 * s, 2] = 0
    return p, d, h


@pytest.mark.parametrize("seed", [0, 1])
def test_segment_box_distance_equals_a_refined_sampling_and_the_lp(seed):
    p, d, h = _random_pairs(1600, seed)
    got = segment_box_distance(torch.tensor(p), torch.tensor(d), torch.tensor(h)).numpy()
    ref = _sampled_then_refined(p, d, h)
    assert np.abs(got - ref).max() < 1e-9
    assert (ref < 0).sum() > 300 and (np.abs(ref) < 1e-3).sum() > 100  # both regimes and near-touching held
    inside = np.nonzero(ref < 0)[0][:60]
    lp = np.array([_inside_lp(p[i], d[i], h[i]) for i in inside])
    assert np.abs(got[inside] - lp).max() < 1e-9


def test_segment_box_distance_of_points_and_touching_segments_is_exact():
    h = torch.tensor([[0.1, 0.2, 0.3]] * 3, dtype=torch.float64)
    p = torch.tensor([[0.3, 0.0, 0.0], [0.0, 0.05, 0.1], [-0.5, 0.2, 0.3]], dtype=torch.float64)
    d = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], dtype=torch.float64)
    got = segment_box_distance(p, d, h)
    # a point 0.2 outside the x face; a point 0.1 inside (nearest face x); a segment along the top edge
    assert torch.allclose(got, torch.tensor([0.2, -0.1, 0.0], dtype=torch.float64), atol=1e-15)


def _scenes():
    yield "household", household_scene()
    for name in LAYOUTS:
        yield name, layout(name, seed=3).scene


def test_checker_clearance_equals_the_golden_section_search_on_every_scene_family():
    robot = ArmRobot.from_urdf()
    lo, hi = robot.limits(torch.zeros(7, dtype=torch.float64))
    g = torch.Generator().manual_seed(0)
    q = lo + (hi - lo) * torch.rand(96, 7, generator=g, dtype=torch.float64)
    centers, radii, a, b, r = robot.collision_bodies(q, backend="pk")
    for name, scene in _scenes():
        got = DenseCollisionChecker(scene, robot).clearance(q)
        spheres = (scene.signed_distance(centers) - radii).amin(-1)
        before = torch.minimum(spheres, (scene.segment_distance_search(a, b) - r).amin(-1))
        # the search is a lower bound, below the exact minimum by at most 0.618^32 of a segment's length
        assert (got - before).abs().max() < 1e-6, name
        assert (got >= before - 1e-12).all(), name
        assert (got < 0).any() and (got > 0).any(), name  # collisions and free configurations both checked
