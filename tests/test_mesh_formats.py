"""Mesh files in every format trimesh writes, in m / cm / mm, for grasp objects and CHOMP scene obstacles.

The oracle is the geometry the test itself wrote: a box or cylinder of known extent, exported by trimesh.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import trimesh

from learch_torch.chomp.mesh import mesh_boxes
from learch_torch.io.mesh_files import read_mesh
from learch_torch.io.notes import DataNote
from learch_torch.tasks.grasp.folder import GraspFolder
from learch_torch.tasks.grasp.objects import load_mesh

EXTENTS = np.array([0.04, 0.06, 0.08])  # m; multiples of 1 mm, exact in text formats at mm and m


def _box(scale: float = 1.0) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=EXTENTS * scale)


def _two_part_glb(path, scale: float = 1.0) -> np.ndarray:
    """A GLB scene of a box and a cylinder moved by +0.1 m in x; returns the union's (2, 3) bounds (m)."""
    scene = trimesh.Scene()
    scene.add_geometry(_box(scale), node_name="box")
    cyl = trimesh.creation.cylinder(radius=0.02 * scale, height=0.05 * scale, sections=16)
    shift = trimesh.transformations.translation_matrix([0.1 * scale, 0, 0])
    scene.add_geometry(cyl, node_name="cyl", transform=shift)
    scene.export(path)
    bounds = np.stack([_box(scale).bounds, cyl.bounds + [0.1 * scale, 0, 0]])
    return np.array([bounds[:, 0].min(0), bounds[:, 1].max(0)]) / scale


@pytest.mark.parametrize("suffix", [".stl", ".off", ".ply", ".obj"])
def test_each_format_reads_the_written_box(tmp_path, suffix):
    path = tmp_path / f"box{suffix}"
    _box().export(path)
    mesh = read_mesh(path)
    assert np.allclose(np.ptp(mesh.vertices, axis=0), EXTENTS, atol=1e-7)  # STL is float32
    assert np.allclose(load_mesh(path).bounds, _box().bounds, atol=1e-7)


def test_a_two_part_glb_gives_the_union_with_a_note(tmp_path):
    path = tmp_path / "pair.glb"
    bounds = _two_part_glb(path)
    with pytest.warns(DataNote, match=r"pair\.glb: 2 parts joined"):
        mesh = read_mesh(path)
    assert np.allclose(mesh.bounds, bounds, atol=1e-6)  # GLB is float32
    with pytest.warns(DataNote, match="2 parts"):
        obj = load_mesh(path)
    assert np.allclose(obj.bounds, bounds, atol=1e-6)


def test_millimetres_with_units_equal_metres(tmp_path):
    _box().export(tmp_path / "m.obj")
    _box(1000.0).export(tmp_path / "mm.obj")
    with pytest.warns(DataNote, match=r"mm\.obj: scaled from mm to metres"):
        mm = load_mesh(tmp_path / "mm.obj", units="mm")
    m = load_mesh(tmp_path / "m.obj")
    assert np.abs(mm.mesh.vertices - m.mesh.vertices).max() < 1e-9


def test_millimetres_without_units_are_refused_naming_the_file(tmp_path):
    _box(1000.0).export(tmp_path / "mug.stl")
    with pytest.raises(
        ValueError, match=r"mug\.stl: the mesh is 80 m across.*are its units mm\? give units: mm"
    ):
        load_mesh(tmp_path / "mug.stl")
    with pytest.raises(ValueError, match=r"units must be one of \['m', 'cm', 'mm'\], got 'inch'"):
        load_mesh(tmp_path / "mug.stl", units="inch")


def test_bad_files_get_one_line_errors_naming_them(tmp_path):
    (tmp_path / "x.dae").write_text("x")
    with pytest.raises(ValueError, match=r"x\.dae: mesh files must be one of .*'\.glb'"):
        read_mesh(tmp_path / "x.dae")
    (tmp_path / "bad.stl").write_bytes(b"\x00\x01garbage")
    with pytest.raises(ValueError, match=r"bad\.stl: (not a readable mesh|the mesh has no faces)"):
        read_mesh(tmp_path / "bad.stl")
    (tmp_path / "empty.off").write_text("OFF\n0 0 0\n")
    with pytest.raises(ValueError, match=r"empty\.off: (not a readable mesh|the mesh has no faces)"):
        read_mesh(tmp_path / "empty.off")


def test_the_grasp_folder_reads_units_from_the_object_json(tmp_path):
    split = tmp_path / "train"
    split.mkdir()
    _box(1000.0).export(split / "brick.ply")
    grasp = {"approach": [0, 0, -1], "roll": 0.0, "spread": 0.0, "standoff": 0.0}
    (split / "brick.json").write_text(json.dumps({"units": "mm", "grasps": [grasp]}))
    with pytest.warns(DataNote, match="scaled from mm"):
        (rec,) = GraspFolder().read_split(tmp_path, "train")
    assert np.allclose(np.ptp(rec.obj.mesh.vertices, axis=0), EXTENTS, atol=1e-9)
    (split / "brick.json").write_text(json.dumps({"units": "feet", "grasps": [grasp]}))
    with pytest.raises(ValueError, match=r"brick\.json units: units must be one of"):
        GraspFolder().read_split(tmp_path, "train")


def test_scene_meshes_take_units_and_are_checked(tmp_path):
    _box(1000.0).export(tmp_path / "crate.stl")
    bounds = _two_part_glb(tmp_path / "pair.glb", scale=1000.0)
    with pytest.raises(ValueError, match=r"crate\.stl: the mesh is 80 m across.*give units: mm"):
        mesh_boxes({"path": "crate.stl"}, base_dir=str(tmp_path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataNote)
        boxes = mesh_boxes({"path": "pair.glb", "units": "mm", "pitch": 0.01}, base_dir=str(tmp_path))
    lo = np.min([np.subtract(b.center, np.divide(b.size, 2)) for b in boxes], axis=0)
    hi = np.max([np.add(b.center, np.divide(b.size, 2)) for b in boxes], axis=0)
    # the voxel boxes hold the union of both parts and exceed it by under three voxels
    assert (lo <= bounds[0] + 1e-9).all() and (hi >= bounds[1] - 1e-9).all()
    assert (lo >= bounds[0] - 0.03).all() and (hi <= bounds[1] + 0.03).all()
    with pytest.raises(ValueError, match=r"mesh 0 has unknown keys \['unit'\]"):
        mesh_boxes({"path": "crate.stl", "unit": "mm"}, base_dir=str(tmp_path))
    (tmp_path / "grain.obj").write_text("v 0 0 0\nv 0.001 0 0\nv 0 0.001 0\nv 0 0 0.001\nf 1 2 3\nf 1 2 4\n")
    with pytest.raises(ValueError, match=r"grain\.obj: the mesh is 0\.001 m across, outside 0\.005 to 5 m"):
        mesh_boxes({"path": "grain.obj"}, base_dir=str(tmp_path))


def test_a_grasp_query_takes_units(tmp_path):
    from learch_torch.tasks.grasp.task import GraspTask

    task = GraspTask(preshapes={"rolls": 2, "spreads": 2, "standoffs": 1})
    _box(1000.0).export(tmp_path / "brick.off")
    query = {"object": "brick.off", "approach": [0, 0, -1], "units": "mm"}
    with pytest.warns(DataNote, match="scaled from mm"):
        obj, approach = task.parse_query(query, tmp_path)
    assert np.allclose(np.ptp(obj.mesh.vertices, axis=0), EXTENTS, atol=1e-9) and np.allclose(
        approach, [0, 0, -1]
    )
    with pytest.raises(ValueError, match=r"brick\.off: the mesh is 80 m across.*give units: mm"):
        task.parse_query({"object": "brick.off", "approach": [0, 0, -1]}, tmp_path)
