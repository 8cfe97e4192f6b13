"""The compiled clearance against the torch path (pytorch-kinematics and the closed-form segment distance)."""

import numpy as np
import pytest
import torch

from learch_torch.chomp import ArmRobot, DenseCollisionChecker, _clearance, household_scene
from learch_torch.chomp.body import BodySegment
from learch_torch.chomp.collision import upsample_trajectory
from learch_torch.chomp.families import LAYOUTS, layout
from learch_torch.chomp.fast_clearance import FastClearance
from learch_torch.chomp.scene import Box, Scene, segment_box_distance
from tests.test_chomp_collision_exact import _random_pairs

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def wam() -> ArmRobot:
    return ArmRobot.from_urdf()


def _random_configurations(robot: ArmRobot, n: int, seed: int) -> torch.Tensor:
    lo, hi = robot.limits(torch.zeros(robot.dof, dtype=torch.float64))
    g = torch.Generator().manual_seed(seed)
    return lo + (hi - lo) * torch.rand(n, robot.dof, generator=g, dtype=torch.float64)


def _near_touching(checker: DenseCollisionChecker, q: torch.Tensor, steps: int = 40) -> torch.Tensor:
    """Configurations within about 1e-10 m of touching: bisection (on the torch clearance) between free and
    colliding configurations of ``q``."""
    c = checker.clearance(q, backend="torch")
    free, hit = q[c > 0], q[c < 0]
    k = min(len(free), len(hit))
    lo, hi = free[:k], hit[:k]  # clearance > 0 at lo, < 0 at hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        positive = (checker.clearance(mid, backend="torch") > 0).unsqueeze(1)
        lo, hi = torch.where(positive, mid, lo), torch.where(positive, hi, mid)
    return torch.cat([lo, hi])


@pytest.mark.parametrize("name", ["household", *LAYOUTS])
def test_kernel_equals_the_torch_clearance_in_every_scene_family(wam, name):
    scene = household_scene() if name == "household" else layout(name, seed=0).scene
    checker = DenseCollisionChecker(scene, wam)
    q = _random_configurations(wam, 400, seed=1)
    want = checker.clearance(q, backend="torch")
    got = checker.clearance(q, backend="kernel")
    assert got.dtype == torch.float64 and got.shape == (400,)
    assert (want < 0).any() and (want > 0).any()  # in collision and free
    np.testing.assert_allclose(got.numpy(), want.numpy(), rtol=0, atol=1e-9)
    near = _near_touching(checker, q[:64])
    want_near = checker.clearance(near, backend="torch")
    assert want_near.abs().max() < 1e-8  # the bisection reached contact
    np.testing.assert_allclose(checker.clearance(near).numpy(), want_near.numpy(), rtol=0, atol=1e-9)


def test_kernel_forward_kinematics_equals_pytorch_kinematics(wam):
    q = _random_configurations(wam, 64, seed=2)
    got = FastClearance(household_scene(), wam).frames(q)
    want = wam.link_frames(q, backend="pk")
    assert got.shape == want.shape
    np.testing.assert_allclose(got.numpy(), want.numpy(), rtol=0, atol=1e-12)


_TILTED = """<?xml version="1.0"?>
<robot name="tilted">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0.05 0.1" rpy="0 0.4 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="fixed" type="fixed"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.25" rpy="0.3 0 0"/></joint>
</robot>
"""


def test_general_joint_axes_and_fixed_joints_match_pytorch_kinematics(tmp_path):
    path = tmp_path / "tilted.urdf"
    path.write_text(_TILTED)
    body = (
        BodySegment("l1", (0.0, 0.0, 0.0), (0.2, 0.0, 0.1), 0.03, 5, "capsule"),
        BodySegment("l3", (0.0, 0.0, 0.0), (0.0, 0.1, 0.0), 0.02, 3),
    )
    robot = ArmRobot.from_urdf(path, end_link="l3", body=body)
    scene = Scene(
        (Box("a", (0.3, 0.0, 0.4), (0.2, 0.3, 0.1), 0.5), Box("b", (0.0, 0.3, 0.6), (0.1, 0.1, 0.4)))
    )
    q = _random_configurations(robot, 300, seed=3)
    fast = FastClearance(scene, robot)
    np.testing.assert_allclose(
        fast.frames(q).numpy(), robot.link_frames(q, backend="pk").numpy(), rtol=0, atol=1e-12
    )
    want = DenseCollisionChecker(scene, robot).clearance(q, backend="torch")
    assert (want < 0).any() and (want > 0).any()
    np.testing.assert_allclose(fast(q).numpy(), want.numpy(), rtol=0, atol=1e-9)


def test_a_scene_of_many_turned_boxes_equals_the_torch_clearance(wam):
    """700 small boxes, each turned: more than the kernel's work space on the stack holds, so it allocates."""
    rng = np.random.default_rng(7)
    boxes = tuple(
        Box(
            f"b{i}",
            tuple(rng.uniform([0.35, -1.0, -0.3], [1.1, 1.0, 1.2])),
            tuple(rng.uniform(0.005, 0.03, 3)),
            y,
        )
        for i, y in enumerate(rng.uniform(-np.pi, np.pi, 700))
    )
    scene = Scene(boxes)
    q = _random_configurations(wam, 60, seed=8)
    want = DenseCollisionChecker(scene, wam).clearance(q, backend="torch")
    assert (want < 0).any() and (want > 0).any()
    np.testing.assert_allclose(FastClearance(scene, wam)(q).numpy(), want.numpy(), rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_kernel_segment_box_equals_the_torch_closed_form_in_the_special_cases(seed):
    p, d, h = _random_pairs(4000, seed)
    out = np.empty(len(p))
    _clearance.segment_box(p, d, h, out)
    want = segment_box_distance(torch.tensor(p), torch.tensor(d), torch.tensor(h)).numpy()
    np.testing.assert_allclose(out, want, rtol=0, atol=1e-12)


def test_threads_and_dtypes_do_not_change_the_result(wam):
    fast = FastClearance(household_scene(), wam)
    q = _random_configurations(wam, 100, seed=4)
    one = fast(q, threads=1)
    assert torch.equal(one, fast(q, threads=3))
    assert torch.equal(fast(q[:0]), torch.empty(0, dtype=torch.float64))
    f32 = fast(q.float())
    assert f32.dtype == torch.float32
    np.testing.assert_allclose(f32.numpy(), fast(q.float().double()).float().numpy(), rtol=0, atol=0)


def test_checker_uses_the_kernel_on_cpu_and_check_agrees_with_the_torch_path(wam):
    checker = DenseCollisionChecker(household_scene(), wam)
    q = _random_configurations(wam, 12 * 7, seed=5).reshape(12, 7, 7)  # 12 trajectories of 7 waypoints
    report = checker.check(q)
    dense = upsample_trajectory(q, checker.upsample).reshape(-1, 7)
    want = checker.clearance(dense, backend="torch").reshape(12, -1).min(1).values
    np.testing.assert_allclose(report.min_clearance.numpy(), want.numpy(), rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="backend must be 'auto', 'kernel' or 'torch'"):
        checker.clearance(q[0], backend="numpy")


def test_bad_input_is_one_line_errors(wam):
    fast = FastClearance(household_scene(), wam)
    q = _random_configurations(wam, 4, seed=6)
    with pytest.raises(ValueError, match=r"configurations must be \(N, 7\), got shape \(4, 6\)"):
        fast(q[:, :6])
    with pytest.raises(ValueError, match=r"configurations must be \(N, 7\), got shape \(7,\)"):
        fast(q[0])
    with pytest.raises(ValueError, match="configurations must be floating point"):
        fast(q.long())
    with pytest.raises(TypeError, match="configurations must be a torch.Tensor"):
        fast(q.numpy())
    bad = q.clone()
    bad[2, 3] = float("nan")
    with pytest.raises(ValueError, match=r"configuration 2 has a non-finite joint angle \(joint 3\)"):
        fast(bad)
    bad[2, 3] = float("inf")
    with pytest.raises(ValueError, match="non-finite"):
        fast.frames(bad)
    with pytest.raises(ValueError, match="threads must be a positive integer"):
        fast(q, threads=0)


def test_the_numpy_entry_equals_the_tensor_one(wam):
    fast = FastClearance(household_scene(), wam)
    q = _random_configurations(wam, 20, seed=9)
    assert np.array_equal(fast.array(q.numpy()), fast(q).numpy())
    assert np.array_equal(fast.array(q.numpy()[:1].astype(np.float32)), fast(q[:1].float().double()).numpy())
    with pytest.raises(ValueError, match=r"configurations must be \(N, 7\), got shape \(7,\)"):
        fast.array(q.numpy()[0])
    with pytest.raises(ValueError, match="configurations must be floating point"):
        fast.array(q.numpy().astype(np.int64))
