"""The dense collision check against exact boxes."""

import pytest
import torch

from learch_torch.chomp import ArmRobot, Box, DenseCollisionChecker, Scene, upsample_trajectory

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_upsample_keeps_waypoints_and_interpolates_linearly():
    traj = torch.tensor([[[0.0, 0.0], [1.0, 2.0], [1.0, -2.0]]])
    dense = upsample_trajectory(traj, 4)
    assert dense.shape == (1, 9, 2)
    assert torch.equal(dense[0, ::4], traj[0])
    assert torch.allclose(dense[0, 1], torch.tensor([0.25, 0.5]))
    with pytest.raises(ValueError):
        upsample_trajectory(traj, 0)


def test_clearance_is_exact_and_collisions_between_waypoints_are_caught():
    robot = ArmRobot.from_urdf()
    q0 = torch.zeros(1, 7, dtype=torch.float64)  # straight up: the hand capsule ends at z = 1.256 + 0.18
    top = 0.346 + 0.55 + 0.3 + 0.06 + 0.18 + 0.065  # its top (radius 0.065)
    scene = Scene((Box("ceiling", (0.0, 0.0, top + 0.1 + 0.05), (1.0, 1.0, 0.1)),))
    report = DenseCollisionChecker(scene, robot).check(torch.stack([q0, q0], 1))
    assert float(report.min_clearance[0]) == pytest.approx(0.1, abs=1e-6)
    assert bool(report.success[0])
    # a thin wall that both waypoints avoid but the motion between them crosses
    wall = Scene((Box("wall", (0.0, 0.0, 1.5), (0.02, 2.0, 1.0)),))
    a = torch.tensor([[1.0, 0.5, 0, 0, 0, 0, 0]], dtype=torch.float64)
    b = torch.tensor([[1.0, -0.5, 0, 0, 0, 0, 0]], dtype=torch.float64)
    coarse = DenseCollisionChecker(wall, robot, upsample=1).check(torch.stack([a, b], 1))
    dense = DenseCollisionChecker(wall, robot, upsample=4).check(torch.stack([a, b], 1))
    assert bool(coarse.collision_free[0]) and not bool(dense.collision_free[0])


def test_joint_limits_are_checked():
    robot = ArmRobot.from_urdf()
    scene = Scene((Box("far", (5.0, 5.0, 5.0), (0.1, 0.1, 0.1)),))
    traj = torch.zeros(2, 3, 7, dtype=torch.float64)
    traj[1, 1, 3] = 3.2  # elbow past its upper limit 3.1
    report = DenseCollisionChecker(scene, robot).check(traj)
    assert report.within_limits.tolist() == [True, False]
    assert report.success.tolist() == [True, False]
    with pytest.raises(ValueError, match="trajectory"):
        DenseCollisionChecker(scene, robot).check(torch.zeros(2, 7))
