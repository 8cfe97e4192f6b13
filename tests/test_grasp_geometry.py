"""Objects, fields, rays, the controller and the loss against closed forms and brute force."""

import itertools
import math

import numpy as np
import pytest
import torch
import trimesh

from learch_torch.tasks.grasp.controller import PreshapeGrid, simulate_grasps
from learch_torch.tasks.grasp.features import PCAProjection, cast_rays
from learch_torch.tasks.grasp.hand import BarrettHand
from learch_torch.tasks.grasp.loss import fingertip_loss
from learch_torch.tasks.grasp.objects import KINDS, GraspObject, ObjectField, generate_object, load_mesh

R = 0.05


@pytest.fixture(scope="module")
def sphere():
    return ObjectField(GraspObject("s", [trimesh.creation.icosphere(4, radius=R)]))


def test_sphere_and_box_fields_match_closed_forms(sphere):
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.08, 0.08, (4000, 3))
    true = np.linalg.norm(p, axis=1) - R
    near = np.abs(true) < 0.02
    d = sphere.distance(torch.tensor(p)).numpy()
    assert (
        np.abs(d - true)[near].max() < 0.7 * sphere.voxel
        and abs((d - true)[near].mean()) < 0.1 * sphere.voxel
    )
    half = np.array([0.03, 0.04, 0.05])
    box = ObjectField(GraspObject("b", [trimesh.creation.box(extents=2 * half)]))
    q = np.abs(p) - half
    tbox = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
    near = np.abs(tbox) < 0.02
    db = box.distance(torch.tensor(p)).numpy()
    assert np.abs(db - tbox)[near].max() < 0.7 * box.voxel
    # the lean lookup equals the arm's SDF interpolant
    torch.testing.assert_close(sphere.distance(torch.tensor(p)), sphere(torch.tensor(p))[0])


def test_rays_hit_the_sphere_where_the_closed_form_says(sphere):
    rng = np.random.default_rng(1)
    o = rng.normal(size=(200, 3))
    o = o / np.linalg.norm(o, axis=1, keepdims=True) * rng.uniform(0.07, 0.12, (200, 1))
    target = rng.normal(size=(200, 3)) * 0.02
    u = target - o
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    b = (o * u).sum(1)
    disc = b**2 - ((o**2).sum(1) - R**2)
    want = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    got = cast_rays(sphere, torch.tensor(o), torch.tensor(u), max_range=0.3).numpy()
    hit = disc > (0.6 * R) ** 2  # impact parameter below 0.8 R: away from grazing rays
    err = np.abs(got[hit] - want[hit])
    assert (
        hit.sum() > 50
        and np.isfinite(got[hit]).all()
        and err.max() < sphere.voxel
        and np.median(err) < 0.3 * sphere.voxel
    )
    assert np.isinf(got[~np.isfinite(want)]).all()  # misses miss


def test_generated_objects_are_watertight_and_varied():
    rng = np.random.default_rng(2)
    for kind in KINDS:
        obj = generate_object(kind, rng)
        assert all(p.is_watertight for p in obj.parts), kind
        assert 0.02 < obj.radius < 0.12 and np.allclose(obj.center, 0, atol=1e-9)


def test_mesh_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_mesh(tmp_path / "nope.obj")
    bad = tmp_path / "x.txt"
    bad.write_text("x")
    with pytest.raises(ValueError, match="must be one of"):
        load_mesh(bad)
    empty = tmp_path / "e.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(ValueError, match="no faces|not a readable"):
        load_mesh(empty)
    m = trimesh.creation.box(extents=[0.05, 0.05, 0.05])
    m.update_faces(np.arange(len(m.faces)) > 1)  # open it
    m.remove_unreferenced_vertices()
    path = tmp_path / "open.obj"
    m.export(path)
    with pytest.warns(UserWarning, match="not watertight"):
        trimesh.repair.fill_holes = lambda mesh: False  # noqa: ARG005 - force the warning path
        try:
            load_mesh(path)
        finally:
            del trimesh.repair.fill_holes
            import importlib

            importlib.reload(trimesh.repair)


def test_permutation_loss_against_brute_force():
    g = torch.Generator().manual_seed(3)
    demo, tips = (
        torch.randn(3, 3, generator=g, dtype=torch.float64),
        torch.randn(50, 3, 3, generator=g, dtype=torch.float64),
    )
    got = fingertip_loss(demo, tips)
    for c in range(50):
        want = min(
            sum(float((demo[i] - tips[c, p[i]]).norm()) for i in range(3))
            for p in itertools.permutations(range(3))
        )
        assert got[c].item() == pytest.approx(want)
    assert fingertip_loss(demo, demo[[2, 0, 1]][None]).item() == pytest.approx(0.0, abs=1e-12)


def test_pca_recovers_a_dominant_direction():
    g = torch.Generator().manual_seed(4)
    x = torch.randn(500, 1, generator=g, dtype=torch.float64) * torch.tensor([[3.0, 4.0, 0.0]]) / 5 * 10
    x = x + 0.01 * torch.randn(500, 3, generator=g, dtype=torch.float64)
    pca = PCAProjection.fit(x, 2)
    np.testing.assert_allclose(np.abs(pca.components[0]), [0.6, 0.8, 0.0], atol=1e-3)
    again = PCAProjection.from_state_dict(pca.state_dict())
    torch.testing.assert_close(again(x), pca(x))


def test_controller_touches_a_sphere_from_above(sphere):
    hand = BarrettHand()
    grid = PreshapeGrid(rolls=4, spreads=3, standoffs=2, max_standoff=0.02)
    gs = simulate_grasps(hand, sphere, [0.0, 0.0, -1.0], grid)
    assert len(gs) == 24
    # standoff 0: the palm spheres nearest the centre (0, +-14.2 mm, 12 mm behind the face) touch the sphere
    want = math.sqrt((R + 0.012) ** 2 - 0.0425 / 3 * 0.0425 / 3) - 0.012
    d0 = gs.palm_distance[gs.preshape[:, 2] == 0]
    assert np.abs(d0.numpy() - want).max() < 0.7 * sphere.voxel
    # the standoff adds to the distance; every closed finger ends touching or at its limit, never deep inside
    assert torch.allclose(gs.palm_distance[1::2] - gs.palm_distance[0::2], torch.tensor(0.02), atol=1e-6)
    assert gs.clearance.min().item() > -2 * sphere.voxel and bool(gs.contact[:, 1:].all())
    # hand frame: z along the approach
    np.testing.assert_allclose(gs.rotation[:, :, 2].numpy(), np.tile([0, 0, -1.0], (24, 1)), atol=1e-6)
    # tips interpolated in the closing table equal forward kinematics at the final joint values
    fk = gs.to_world(hand.fingertips(gs.actuated.double()).float())
    assert (fk - gs.tips).abs().max().item() < 1e-4


def test_preshape_grid_cells_and_errors():
    grid = PreshapeGrid()
    assert grid.size == 2496
    v = grid.values()
    k = grid.nearest(v[777, 0] + 2 * math.pi, v[777, 1], v[777, 2])
    assert k == 777
    with pytest.raises(ValueError, match="spread 4.0 rad lies outside"):
        grid.nearest(0.0, 4.0, 0.0, "x.json grasps[0]")
    with pytest.raises(ValueError, match="x.json grasps\\[1\\]: standoff 0.5 m lies outside"):
        grid.nearest(0.0, 1.0, 0.5, "x.json grasps[1]")
