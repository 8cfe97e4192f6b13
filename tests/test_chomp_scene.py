"""Scene robustness: capsules, the URDF's collision geometry inside the body, margins, grids, scene files."""

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import torch

from learch_torch.chomp import (
    ArmRobot,
    BodySegment,
    Box,
    DenseCollisionChecker,
    Scene,
    SignedDistanceField,
    VoxelGrid,
    default_urdf_path,
    household_scene,
    load_scene,
    sample_segments,
    scene_from_config,
)

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def robot():
    return ArmRobot.from_urdf()


def test_segment_distance_is_the_minimum_along_the_segment():
    scene = Scene(
        (Box("a", (0.1, 0.2, 0.3), (0.3, 0.2, 0.5), 0.4), Box("b", (-0.5, 0.0, 0.0), (0.1, 0.1, 0.1)))
    )
    g = torch.Generator().manual_seed(0)
    a = torch.rand(100, 3, generator=g, dtype=torch.float64) * 2 - 1
    b = torch.rand(100, 3, generator=g, dtype=torch.float64) * 2 - 1
    t = torch.linspace(0, 1, 5001, dtype=torch.float64)
    brute = scene.signed_distance(a[:, None] + t[None, :, None] * (b - a)[:, None]).min(1).values
    got = scene.segment_distance(a, b)
    # brute force samples every 2e-4 of a segment (at most 7e-4 m apart): it can only be a little higher
    assert (got <= brute + 1e-12).all() and (brute - got).max() < 4e-4


def test_capsule_spheres_cover_the_capsule():
    seg = BodySegment("wam/link3", (0.0, 0.0, 0.0), (0.0, 0.0, 0.55), 0.06, 10, "capsule")
    _, centres, radii = sample_segments([seg])
    assert radii[0] == pytest.approx(math.hypot(0.06, 0.55 / 9 / 2))
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.07, 0.07, (20000, 3)) + [0, 0, 0.275]
    p[:, 2] = rng.uniform(-0.06, 0.61, 20000)
    axis_t = np.clip(p[:, 2] / 0.55, 0, 1)
    in_capsule = np.linalg.norm(p - np.outer(axis_t, [0, 0, 0.55]), axis=1) <= 0.06
    in_spheres = (np.linalg.norm(p[:, None] - centres[None], axis=-1) <= radii[None]).any(1)
    assert in_capsule.sum() > 1000 and in_spheres[in_capsule].all()
    with pytest.raises(ValueError, match="shape must be one of"):
        BodySegment("wam/link3", (0, 0, 0), (0, 0, 1), 0.1, 4, "cylinder")


def _urdf_collision_points(rng, per_shape=4000):
    """Points filling the URDF's collision geometry of the moving links, in link coordinates: link -> (N, 3)."""
    root = ET.parse(default_urdf_path()).getroot()
    out = {}
    for link in root.findall("link"):
        name = link.get("name")
        if name in ("wam/base", "wam/link1"):  # fixed or turning about its own axis: not in the body model
            continue
        for col in link.findall("collision"):
            xyz = np.array([float(v) for v in col.find("origin").get("xyz").split()])
            geo = col.find("geometry")[0]
            if geo.tag == "box":
                size = np.array([float(v) for v in geo.get("size").split()])
                pts = rng.uniform(-0.5, 0.5, (per_shape, 3)) * size
                pts[:8] = (
                    np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
                    * size
                )
            elif geo.tag == "cylinder":
                r, h = float(geo.get("radius")), float(geo.get("length"))
                ang = rng.uniform(0, 2 * np.pi, per_shape)
                rad = r * np.sqrt(rng.uniform(0, 1, per_shape))
                rad[:200] = r  # the rim
                pts = np.stack(
                    [rad * np.cos(ang), rad * np.sin(ang), rng.uniform(-h / 2, h / 2, per_shape)], 1
                )
            else:
                r = float(geo.get("radius"))
                v = rng.normal(size=(per_shape, 3))
                pts = (
                    v
                    / np.linalg.norm(v, axis=1, keepdims=True)
                    * r
                    * rng.uniform(0, 1, (per_shape, 1)) ** (1 / 3)
                )
            out.setdefault(name, []).append(pts + xyz)
    return {k: np.concatenate(v) for k, v in out.items()}


def test_the_body_holds_the_urdf_collision_geometry_of_every_moving_link(robot):
    rng = np.random.default_rng(1)
    q = torch.tensor(rng.uniform(robot.lower.numpy(), robot.upper.numpy(), (6, 7)))
    frames = robot.link_frames(q, backend="pk")  # (6, F, 4, 4)
    centers, radii, a, b, r = robot.collision_bodies(q)
    for link, local in _urdf_collision_points(rng).items():
        T = frames[:, robot.frame_names.index(link)]
        world = (
            torch.einsum("cij,nj->cni", T[:, :3, :3], torch.tensor(local)) + T[:, None, :3, 3]
        )  # (6, N, 3)
        d_sph = (torch.cdist(world, centers) - radii).amin(-1)
        ab = b - a  # (6, K, 3)
        t = ((world[:, :, None] - a[:, None]) * ab[:, None]).sum(-1) / (ab * ab).sum(-1)[:, None]
        closest = a[:, None] + t.clamp(0, 1)[..., None] * ab[:, None]
        d_cap = ((world[:, :, None] - closest).norm(dim=-1) - r).amin(-1)
        assert (torch.minimum(d_sph, d_cap) <= 1e-9).all(), link


def test_margin_of_the_success_check(robot):
    q0 = torch.zeros(1, 2, 7, dtype=torch.float64)
    top = 0.346 + 0.55 + 0.3 + 0.06 + 0.18 + 0.065  # the hand capsule's top with the arm straight up
    scene = Scene((Box("ceiling", (0.0, 0.0, top + 0.05 + 0.05), (1.0, 1.0, 0.1)),))  # 5 cm above it
    assert bool(DenseCollisionChecker(scene, robot, margin=0.04).check(q0).success[0])
    assert not bool(DenseCollisionChecker(scene, robot, margin=0.06).check(q0).success[0])
    with pytest.raises(ValueError, match="margin must be >= 0"):
        DenseCollisionChecker(scene, robot, margin=-0.1)


def test_boxes_outside_an_explicit_grid_are_an_error_and_a_fitted_grid_holds_them(robot):
    scene = Scene(household_scene().boxes + (Box("tall cabinet", (0.3, -1.0, 0.6), (0.3, 0.3, 0.4)),))
    with pytest.raises(ValueError, match=r"\['tall cabinet'\] reach outside the distance-field grid"):
        SignedDistanceField.from_scene(scene, VoxelGrid())
    center, radius = robot.reach()
    grid = VoxelGrid.fit(scene, 0.05, (center - radius, center + radius))
    cabinet = scene.boxes[-1]
    assert grid.contains_box(cabinet) and grid.voxel <= 0.05
    field = SignedDistanceField.from_scene(scene, grid, clip=True)
    inside = torch.tensor([[0.3, -1.1, 0.6]], dtype=torch.float64)
    assert float(field(inside)[0]) < 0  # the cabinet is in the field, not dropped
    # the reach ball bounds every body point of random configurations
    q = robot.lower + (robot.upper - robot.lower) * torch.rand(
        2000, 7, generator=torch.Generator().manual_seed(0), dtype=torch.float64
    )
    far = ((robot.body_points(q) - torch.tensor(center)).norm(dim=-1) + robot.point_radius).max()
    assert float(far) <= radius


def test_scene_files_in_yaml_and_json(tmp_path):
    boxes = [
        {"name": "pillar", "center": [0.4, 0.4, 0.2], "size": [0.06, 0.06, 1.2]},
        {"name": "board", "lower": [0.1, 0.55, 0.135], "upper": [0.7, 0.84, 0.165]},
        {"center": [0.6, -0.6, 0.6], "size": [0.5, 0.03, 0.6], "yaw": -1.3},
    ]
    (tmp_path / "s.json").write_text(json.dumps(boxes))
    (tmp_path / "s.yaml").write_text("boxes:\n" + "".join(f"  - {json.dumps(b)}\n" for b in boxes))
    a, b = load_scene(str(tmp_path / "s.json")), load_scene(str(tmp_path / "s.yaml"))
    assert a == b and [x.name for x in a.boxes] == ["pillar", "board", "box2"]
    assert a.boxes[1].center == pytest.approx((0.4, 0.695, 0.15)) and a.boxes[1].size == pytest.approx(
        (0.6, 0.29, 0.03)
    )
    with pytest.raises(ValueError, match="unknown keys"):
        scene_from_config([{"center": [0, 0, 0], "size": [1, 1, 1], "colour": "red"}])
    with pytest.raises(ValueError, match="lacks"):
        scene_from_config([{"center": [0, 0, 0]}])
    with pytest.raises(ValueError, match="not found"):
        load_scene(str(tmp_path / "missing.yaml"))
    (tmp_path / "bad.yaml").write_text("boxes: [unclosed")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_scene(str(tmp_path / "bad.yaml"))


def test_a_mesh_is_held_by_its_voxel_boxes(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    mesh = trimesh.creation.cylinder(radius=0.1, height=0.3)
    mesh.export(tmp_path / "vase.stl")
    spec = {"meshes": [{"path": "vase.stl", "position": [0.5, 0.0, 0.2], "pitch": 0.02}]}
    (tmp_path / "scene.json").write_text(json.dumps(spec))
    scene = load_scene(str(tmp_path / "scene.json"))
    assert 0 < len(scene.boxes) < 100
    surface = torch.tensor(mesh.sample(3000, seed=0) + np.array([0.5, 0.0, 0.2]))
    assert (scene.signed_distance(surface) <= 0).all()  # the boxes contain the mesh
    corners = np.array([c for b in scene.boxes for c in b.corners()])
    assert (corners.min(0) >= [0.5 - 0.1 - 0.05, -0.15, 0.05 - 0.05]).all()  # and exceed it by < 2.5 voxels
    assert (corners.max(0) <= [0.5 + 0.1 + 0.05, 0.15, 0.35 + 0.05]).all()


def test_scene_is_geometry_only_and_the_scene_modules_import_one_way():
    """``scene`` <- ``mesh`` <- ``urdf_scene`` <- ``scene_files``: scene.py imports no other chomp module (no cycle
    with mesh.py)."""
    import ast
    import importlib
    import pathlib

    def chomp_imports(module: str) -> set[str]:
        tree = ast.parse(pathlib.Path(importlib.import_module(module).__file__).read_text())
        names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        return {n for n in names if n.startswith("learch_torch.chomp")}

    assert chomp_imports("learch_torch.chomp.scene") == set()
    assert chomp_imports("learch_torch.chomp.mesh") == {"learch_torch.chomp.scene"}
    assert chomp_imports("learch_torch.chomp.urdf_scene") == {
        "learch_torch.chomp.mesh",
        "learch_torch.chomp.scene",
    }
    assert chomp_imports("learch_torch.chomp.scene_files") == {
        "learch_torch.chomp.mesh",
        "learch_torch.chomp.scene",
        "learch_torch.chomp.urdf_scene",
    }
