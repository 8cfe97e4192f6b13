"""Distance field against exact box distances, trilinear lookup against closed forms."""

import math
import time

import numpy as np
import pytest
import torch

from learch_torch.chomp import Box, Scene, SignedDistanceField, VoxelGrid, household_scene, occupancy_grid

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def box_distance(p: np.ndarray, center, size) -> np.ndarray:
    """Closed-form signed distance to an axis-aligned box."""
    q = np.abs(p - np.asarray(center)) - np.asarray(size) / 2
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)


def test_scene_distance_is_exact_for_boxes():
    rng = np.random.default_rng(0)
    box = Box("b", (0.1, -0.2, 0.3), (0.4, 0.2, 0.6))
    p = rng.uniform(-1, 1, (2000, 3))
    got = Scene((box,)).signed_distance(torch.tensor(p)).numpy()
    np.testing.assert_allclose(got, box_distance(p, box.center, box.size), atol=1e-12)
    # a box turned by 90 degrees is the box with x and y sizes swapped
    turned = Box("t", (0.1, -0.2, 0.3), (0.2, 0.4, 0.6), yaw=math.pi / 2)
    got = Scene((turned,)).signed_distance(torch.tensor(p)).numpy()
    np.testing.assert_allclose(got, box_distance(p, box.center, box.size), atol=1e-12)


def test_field_matches_analytic_box_distance():
    box = Box("b", (0.1, 0.05, 0.0), (0.5, 0.3, 0.2))
    grid = VoxelGrid(lower=(-1.0, -1.0, -1.0), size=2.0, resolution=50)
    field = SignedDistanceField.from_scene(Scene((box,)), grid)
    h = grid.voxel
    rng = np.random.default_rng(1)
    p = rng.uniform(-0.9, 0.9, (20000, 3))
    exact = box_distance(p, box.center, box.size)
    d, g = field(torch.tensor(p))
    err = d.numpy() - exact
    outside = exact > 0
    # voxels within h/2 of the box count as occupied, so the field errs on the safe side, by about a voxel
    assert err[outside].max() < 0.25 * h
    assert err[outside].min() > -1.5 * h
    assert np.abs(err[outside]).mean() < 0.7 * h
    deep = exact < -1.5 * h
    assert (d.numpy()[deep] < 0).all()
    # away from edges the gradient is the face normal
    far = (exact > 2 * h) & (np.abs(p[:, 0] - 0.1) < 0.15) & (np.abs(p[:, 1] - 0.05) < 0.1)
    normal = np.sign(p[far, 2])
    cos = (g.numpy()[far, 2] * normal) / np.linalg.norm(g.numpy()[far], axis=1)
    assert far.sum() > 50 and (cos > 0.97).all()


def test_trilinear_lookup_is_exact_for_linear_fields():
    a, c = np.array([0.3, -1.2, 0.7]), 0.25
    grid = VoxelGrid(lower=(-1.0, -0.5, 0.0), size=1.5, resolution=12)
    centers = grid.centers()
    field = SignedDistanceField(centers @ a + c, grid.lower, grid.voxel)
    rng = np.random.default_rng(2)
    lo = np.asarray(grid.lower) + grid.voxel / 2
    p = rng.uniform(lo, lo + grid.size - grid.voxel, (500, 3))  # between the outermost voxel centres
    for dtype, tol in ((torch.float64, 1e-12), (torch.float32, 1e-5)):
        d, g = field(torch.tensor(p, dtype=dtype))
        assert d.dtype == dtype and g.shape == (500, 3)
        np.testing.assert_allclose(d.numpy(), p @ a + c, atol=tol)
        np.testing.assert_allclose(g.numpy(), np.broadcast_to(a, (500, 3)), atol=tol * 10)


def test_lookup_gradient_is_autograd_gradient_and_outside_points_grow():
    field = SignedDistanceField.from_scene(household_scene())
    rng = np.random.default_rng(3)
    p = torch.tensor(rng.uniform(-1.2, 1.8, (400, 3)), requires_grad=True)  # partly outside the grid
    d, g = field(p)
    (auto,) = torch.autograd.grad(d.sum(), p)
    assert torch.allclose(auto, g, atol=1e-10)
    inside = torch.tensor([[0.4, 0.0, 1.3]], dtype=torch.float64)
    above = inside + torch.tensor([[0.0, 0.0, 0.5]], dtype=torch.float64)  # 0.4 m above the grid's top
    assert torch.allclose(
        field(above)[0] - field(torch.tensor([[0.4, 0.0, 1.4 - 1e-9]]))[0], torch.tensor([0.4]).double()
    )


def test_thin_boards_are_never_missed():
    grid = VoxelGrid(lower=(-1.0, -1.0, -1.0), size=2.0, resolution=20)  # 10 cm voxels
    for z in np.linspace(-0.3, 0.3, 13):
        board = Box("board", (0.0, 0.0, float(z)), (0.8, 0.8, 0.01))  # 1 cm thick
        assert occupancy_grid(Scene((board,)), grid).any(axis=(0, 1)).sum() >= 1
        field = SignedDistanceField.from_scene(Scene((board,)), grid)
        assert float(field(torch.tensor([[0.0, 0.0, float(z)]]))[0]) <= 0.0


def test_household_scene_and_field_time():
    scene = household_scene()
    names = [b.name for b in scene.boxes]
    assert "table top" in names and "cupboard door" in names and any("shelf board" in n for n in names)
    c0 = time.process_time()
    field = SignedDistanceField.from_scene(scene)
    cpu = time.process_time() - c0  # CPU time: other load on a shared machine inflates wall time only
    assert field.values.shape == (50, 50, 50)
    assert field.build_seconds is not None and cpu < 1.0  # the benchmark reports the median


def test_bad_input():
    with pytest.raises(ValueError, match="positive"):
        Box("b", (0, 0, 0), (1, 0, 1))
    with pytest.raises(ValueError, match="3-D"):
        SignedDistanceField(np.zeros((4, 4)), (0, 0, 0), 0.1)
    with pytest.raises(ValueError, match=r"boxes \['far'\] reach outside the distance-field grid"):
        SignedDistanceField.from_scene(Scene((Box("far", (50, 50, 50), (1, 1, 1)),)))
    with pytest.raises(ValueError, match="no occupied"):  # clipped away entirely
        SignedDistanceField.from_scene(Scene((Box("far", (50, 50, 50), (1, 1, 1)),)), clip=True)
    field = SignedDistanceField(np.zeros((3, 3, 3)), (0, 0, 0), 0.1)
    with pytest.raises(ValueError, match="last dimension of 3"):
        field(torch.zeros(5, 2))
    with pytest.raises(ValueError, match="at least one box"):
        Scene(())
