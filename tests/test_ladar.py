"""LADAR scenes, features and data files against independent oracles (closed forms, brute force, the noise
model), and the task's one-line errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

pytest.importorskip("maxflow", reason="PyMaxflow (the ladar extra) is not installed")

from learch_torch.structured.amn import AMNModel  # noqa: E402
from learch_torch.tasks.ladar import LadarModel, LadarTask  # noqa: E402
from learch_torch.tasks.ladar.data import read_points, write_points  # noqa: E402
from learch_torch.tasks.ladar.features import (  # noqa: E402
    Whitener,
    height_above_ground,
    knn_edges,
    shape_features,
    spin_images,
)
from learch_torch.tasks.ladar.scene import CLASSES, GeneratedScene, generate_scene, make_scene, scan  # noqa: E402

SMALL = GeneratedScene(points=3000, poses=4)


def test_scan_keeps_first_hits_with_the_stated_range_noise() -> None:
    gen0 = GeneratedScene(points=3000, poses=4, range_noise=0.0)
    gen1 = GeneratedScene(points=3000, poses=4, range_noise=0.05)
    mesh, faces = make_scene(gen0, 0)
    p0, c0 = scan(mesh, faces, gen0, 0)
    p1, c1 = scan(mesh, faces, gen1, 0)
    assert len(p0) == len(p1) <= 3000 and (c0 == c1).all()
    assert set(np.unique(c0)) <= set(range(len(CLASSES))) and {0, 1} <= set(np.unique(c0))
    # noise-free returns lie on the surface
    _, dist, _ = mesh.nearest.on_surface(p0[:200])
    assert dist.max() < 1e-6
    # the noise is along the ray with the stated standard deviation
    delta = np.linalg.norm(p1 - p0, axis=1)
    assert np.sqrt((delta**2).mean()) == pytest.approx(0.05, rel=0.1)


def test_scan_is_occluded_a_wall_behind_a_box_is_not_seen_through_it() -> None:
    import trimesh

    gen = GeneratedScene(points=4000, poses=1, range_noise=0.0, size=10.0)
    box = trimesh.creation.box(extents=[1.0, 1.0, 4.0])
    box.apply_translation([3.0, 0.0, 2.0])
    wall = trimesh.creation.box(extents=[0.2, 20.0, 8.0])
    wall.apply_translation([8.0, 0.0, 4.0])
    ground = trimesh.creation.box(extents=[30.0, 30.0, 0.1])
    ground.apply_translation([0.0, 0.0, -0.05])
    mesh = trimesh.util.concatenate([ground, box, wall])
    faces = np.repeat([0, 1, 2], [len(ground.faces), len(box.faces), len(wall.faces)])
    pts, cls = scan(mesh, faces, gen, 0)
    # scanner at x = 0 (one pose at the path's middle): the box's shadow on the wall (|y| small, z < 4) is empty
    on_wall = pts[cls == 2]
    shadow = (np.abs(on_wall[:, 1]) < 0.5 * 8.0 / 3.0 * 0.8) & (on_wall[:, 2] < 3.0) & (on_wall[:, 2] > 2.1)
    assert len(on_wall) > 50 and not shadow.any()
    assert (cls == 1).sum() > 10


def test_height_and_shape_features_on_closed_forms() -> None:
    r = np.random.default_rng(0)
    plane = np.column_stack([r.uniform(0, 10, 400), r.uniform(0, 10, 400), np.zeros(400)])
    pole = np.column_stack([np.full(40, 5.0), np.full(40, 5.0), np.linspace(0.5, 4.0, 40)])
    pts = np.concatenate([plane, pole])
    h = height_above_ground(pts)
    assert np.allclose(h[:400], 0.0) and np.allclose(h[400:], pole[:, 2])
    nb_plane = np.argsort(((plane[:, None] - plane[None]) ** 2).sum(2), 1)[:, :16]
    f = shape_features(plane, nb_plane)
    assert np.allclose(f[:, 2], 0.0, atol=1e-12) and np.allclose(f[:, 3], 1.0)  # no scatter, normal up
    nb_pole = np.argsort(np.abs(pole[:, 2:3] - pole[None, :, 2]), 1)[:, :8]
    g = shape_features(pole, nb_pole)
    assert np.allclose(g[:, 0], 1.0) and np.allclose(g[:, 4], 1.0)  # linear, vertical
    s = spin_images(plane, nb_plane, radius=1.5, bins=(3, 4))
    assert (s.sum(1) <= 1 + 1e-12).all()
    assert np.allclose(s.reshape(-1, 3, 4)[:, :, [0, 3]], 0.0)  # beta = 0 on a plane: the middle beta bins


def test_knn_edges_and_whitener_against_brute_force() -> None:
    r = np.random.default_rng(1)
    pts = r.normal(size=(60, 3))
    d = ((pts[:, None] - pts[None]) ** 2).sum(2)
    np.fill_diagonal(d, np.inf)
    nn = np.argsort(d, 1)[:, :3]
    want = {(min(i, j), max(i, j)) for i in range(60) for j in nn[i]}
    assert {tuple(e) for e in knn_edges(pts, 3).tolist()} == want
    x = r.normal(size=(500, 4)) @ np.array([[3.0, 0, 0, 0], [1.0, 0.1, 0, 0], [0, 0, 2, 0], [0, 0, 1, 1]])
    w = Whitener.fit(x)
    assert np.allclose(np.cov(w(x), rowvar=False), np.eye(4), atol=1e-3)  # eps = 1e-6 regularises


@pytest.mark.parametrize("suffix", [".npz", ".ply", ".npy"])
def test_point_files_round_trip(tmp_path, suffix: str) -> None:
    pts, lab = generate_scene(SMALL, 0)
    path = tmp_path / f"cloud{suffix}"
    if suffix == ".npy":
        np.save(path, np.column_stack([pts, lab]))
    else:
        write_points(path, pts, lab)
    got, got_lab = read_points(path)
    assert np.allclose(got, pts, atol=1e-5) and got_lab is not None and (got_lab == lab).all()


def test_bad_point_files_and_settings_are_one_line_errors(tmp_path) -> None:
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r"bad.npy: an .npy point cloud is \(n, 3\) or \(n, 4\)"):
        read_points(bad)
    with pytest.raises(ValueError, match=r"a point cloud is .npz, .npy or .ply"):
        (tmp_path / "x.txt").write_text("1 2 3")
        read_points(tmp_path / "x.txt")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_points(tmp_path / "none.ply")
    with pytest.raises(ValueError, match="task.fit.method must be one of"):
        LadarTask(fit={"method": "sgd"})
    with pytest.raises(ValueError, match=r"task.train_scenes must be an integer >= 1"):
        LadarTask(train_scenes=0)
    with pytest.raises(ValueError, match=r"task.fit has unknown keys"):
        LadarTask(fit={"step": 1})
    with pytest.raises(ValueError, match="points must be > 0|points must be an integer >= 1"):
        GeneratedScene(points=0)


def test_model_state_round_trip_and_shape_check() -> None:
    amn = AMNModel(
        torch.randn(4, 18, dtype=torch.float64),
        torch.randn(4, dtype=torch.float64),
        torch.rand(4, 1, dtype=torch.float64),
    )
    model = LadarModel(amn, Whitener(np.zeros(18), np.eye(18)))
    back = LadarTask().fitted_from_state(model.state_dict())
    assert torch.equal(back.amn.W, amn.W) and np.array_equal(back.whitener.transform, np.eye(18))
    with pytest.raises(ValueError, match="has no 'mean'"):
        LadarModel.from_state_dict(amn.state_dict())
