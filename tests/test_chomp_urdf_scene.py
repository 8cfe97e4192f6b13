"""A CHOMP scene from a URDF of the environment: link poses composed along the joints, collision shapes before
visual ones, exact boxes where a box only turns about the vertical, and voxelised shapes that hold every point of
the shape they stand for (checked on points sampled inside each shape, posed by hand)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from learch_torch.chomp.scene_files import load_scene
from learch_torch.chomp.urdf_scene import pose
from learch_torch.io.notes import DataNote

ROOM = """<robot name="room">
  <link name="world"/>
  <link name="table">
    <collision><origin xyz="0 0 0.4" rpy="0 0 0.3"/><geometry><box size="1.0 0.6 0.05"/></geometry></collision>
    <visual><geometry><box size="9 9 9"/></geometry></visual>
  </link>
  <link name="pole"><visual><geometry><cylinder radius="0.05" length="0.8"/></geometry></visual></link>
  <link name="ball"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
  <link name="ramp"><collision><origin rpy="0.4 0 0"/><geometry><box size="0.3 0.3 0.02"/></geometry></collision></link>
  <link name="vase"><collision><geometry><mesh filename="package://room_pkg/meshes/vase.stl" scale="0.5 0.5 0.5"/></geometry></collision></link>
  <link name="arm"/>
  <joint name="table_joint" type="fixed"><parent link="world"/><child link="table"/><origin xyz="0.5 0.2 0"/></joint>
  <joint name="pole_joint" type="fixed"><parent link="table"/><child link="pole"/><origin xyz="0.3 0 0.8"/></joint>
  <joint name="ball_joint" type="fixed"><parent link="world"/><child link="ball"/><origin xyz="-0.4 0 0.3"/></joint>
  <joint name="ramp_joint" type="fixed"><parent link="world"/><child link="ramp"/><origin xyz="0 -0.5 0.2"/></joint>
  <joint name="vase_joint" type="fixed"><parent link="world"/><child link="vase"/><origin xyz="0.2 0.5 0.1" rpy="0 0 1.0"/></joint>
  <joint name="hinge" type="revolute"><parent link="world"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.fixture
def room(tmp_path):
    meshes = tmp_path / "room_pkg" / "meshes"
    meshes.mkdir(parents=True)
    trimesh.creation.cylinder(radius=0.1, height=0.3).export(meshes / "vase.stl")
    urdf = tmp_path / "room_pkg" / "room.urdf"
    urdf.write_text(ROOM)
    return urdf


def _inside(scene, points):
    """Whether each (N, 3) point lies in some box of the scene (boxes turned by their yaw)."""
    hit = np.zeros(len(points), bool)
    for b in scene.boxes:
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        d = points - np.asarray(b.center)
        local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])
        hit |= (np.abs(local) <= np.asarray(b.size) / 2 + 1e-9).all(axis=1)
    return hit


def _sample_box(rng, size, T, n=400):
    local = (rng.random((n, 3)) - 0.5) * np.asarray(size)
    return local @ T[:3, :3].T + T[:3, 3]


def test_every_shape_of_the_room_is_held_by_the_scene(room):
    with pytest.warns(DataNote) as notes:
        scene = load_scene(str(room))
    said = " ".join(str(w.message) for w in notes)
    assert "joints hinge can move: taken at position 0" in said
    assert "links pole have no collision shape: their visual shapes are the obstacles" in said
    rng = np.random.default_rng(0)
    # the table: one exact box (collision, not the 9 m visual), turned by 0.3 rad about z
    (table,) = [b for b in scene.boxes if b.name == "table"]
    assert table.center == pytest.approx((0.5, 0.2, 0.4)) and table.size == (1.0, 0.6, 0.05)
    assert table.yaw == pytest.approx(0.3)
    shapes = {
        "pole": (pose((0.8, 0.2, 0.8), (0, 0, 0)), lambda n: _cylinder(rng, 0.05, 0.8, n)),
        "ball": (pose((-0.4, 0, 0.3), (0, 0, 0)), lambda n: _ball(rng, 0.1, n)),
        "ramp": (pose((0, -0.5, 0.2), (0.4, 0, 0)), lambda n: (rng.random((n, 3)) - 0.5) * [0.3, 0.3, 0.02]),
        "vase": (pose((0.2, 0.5, 0.1), (0, 0, 1.0)), lambda n: _cylinder(rng, 0.05, 0.15, n)),
    }
    for name, (T, local) in shapes.items():
        pts = local(500) @ T[:3, :3].T + T[:3, 3]
        assert _inside(scene, pts).all(), name
    # conservative by about two voxels (0.02 m), not more: points 0.1 m beyond the ball are free
    far = _ball(rng, 1.0, 300)
    far = far / np.linalg.norm(far, axis=1, keepdims=True) * 0.2 + [-0.4, 0, 0.3]
    assert not _inside(scene, far).any()
    assert _inside(scene, _sample_box(rng, (1.0, 0.6, 0.05), pose((0.5, 0.2, 0.4), (0, 0, 0.3)))).all()


def _cylinder(rng, r, h, n):
    a, rad = rng.random(n) * 2 * math.pi, r * np.sqrt(rng.random(n))
    return np.column_stack([rad * np.cos(a), rad * np.sin(a), (rng.random(n) - 0.5) * h])


def _ball(rng, r, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True) * r * rng.random((n, 1)) ** (1 / 3)


def test_pose_is_the_urdf_fixed_axis_rpy():
    r, p, y = 0.3, -0.7, 1.1
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(pose((1, 2, 3), (r, p, y))[:3, :3], rz @ ry @ rx, atol=1e-12)


def test_bad_urdfs_are_refused_in_one_line(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ValueError, match=r"bad\.urdf: not a URDF the parser reads"):
        load_scene(str(bad))
    empty = tmp_path / "empty.urdf"
    empty.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(ValueError, match=r"empty\.urdf: no link has a collision or visual shape"):
        load_scene(str(empty))
    lost = tmp_path / "lost.urdf"
    lost.write_text(
        "<robot name='x'><link name='a'><collision><geometry><mesh filename='package://p/m.stl'/></geometry>"
        "</collision></link></robot>"
    )
    with pytest.raises(ValueError, match=r"lost\.urdf: mesh 'package://p/m.stl' not found"):
        load_scene(str(lost))
