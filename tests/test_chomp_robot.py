"""The WAM model: URDF against the DH table, the kinematics kernel and body points against pytorch-kinematics."""

import math

import numpy as np
import pytest
import torch

from learch_torch.chomp import WAM_BODY, ArmRobot, BodySegment

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")

DH = [  # a, alpha, d, lower, upper (FACTS.md)
    (0.0, -math.pi / 2, 0.0, -2.6, 2.6),
    (0.0, math.pi / 2, 0.0, -2.0, 2.0),
    (0.045, -math.pi / 2, 0.55, -2.8, 2.8),
    (-0.045, math.pi / 2, 0.0, -0.9, 3.1),
    (0.0, -math.pi / 2, 0.3, -4.76, 1.24),
    (0.0, math.pi / 2, 0.0, -1.6, 1.6),
    (0.0, 0.0, 0.06, -3.0, 3.0),
]


def dh_frames(q: np.ndarray) -> list[np.ndarray]:
    """Independent standard-DH chain: T_i = Rz(theta) Tz(d) Tx(a) Rx(alpha), base 0.346 m below frame 0."""
    T = np.eye(4)
    T[2, 3] = 0.346
    out = [T.copy()]
    for (a, al, d, _, _), th in zip(DH, q, strict=True):
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        Ti = np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
        )
        T = T @ Ti
        out.append(T.copy())
    return out  # DH frames 0..7


@pytest.fixture(scope="module")
def robot():
    return ArmRobot.from_urdf()


def test_urdf_limits_and_geometry(robot):
    assert robot.dof == 7
    np.testing.assert_allclose(robot.lower.numpy(), [r[3] for r in DH], atol=1e-6)
    np.testing.assert_allclose(robot.upper.numpy(), [r[4] for r in DH], atol=1e-6)
    frames = robot.link_frames(torch.zeros(7, dtype=torch.float64))
    shoulder = frames[robot.frame_names.index("wam/link1"), :3, 3]
    np.testing.assert_allclose(shoulder.numpy(), [0, 0, 0.346], atol=1e-7)
    hand = frames[robot.frame_names.index("wam/hand"), :3, 3]  # q = 0 points straight up
    np.testing.assert_allclose(hand.numpy(), [0, 0, 0.346 + 0.55 + 0.3 + 0.06], atol=1e-6)


def test_kernel_matches_pytorch_kinematics_and_dh(robot):
    rng = np.random.default_rng(0)
    lo, hi = robot.lower.numpy(), robot.upper.numpy()
    q = torch.tensor(rng.uniform(lo, hi, (4, 5, 7)))
    ours = robot.link_frames(q)  # (4, 5, F, 4, 4)
    theirs = robot.link_frames(q, backend="pk")
    assert ours.shape == (4, 5, len(robot.frame_names), 4, 4)
    assert torch.allclose(ours, theirs, atol=1e-12)
    # the frame after joint i's rotation is DH frame i-1 turned by theta_i; its origin is that of DH frame i-1,
    # and the hand frame is DH frame 7
    for b in range(3):
        dh = dh_frames(q[0, b].numpy())
        for i in range(1, 8):
            f = robot.frame_names.index(f"wam/link{i}")
            np.testing.assert_allclose(ours[0, b, f, :3, 3].numpy(), dh[i - 1][:3, 3], atol=1e-6)
        np.testing.assert_allclose(ours[0, b, -1].numpy(), dh[7], atol=1e-6)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_body_points_match_link_frames(robot, dtype):
    rng = np.random.default_rng(1)
    q = torch.tensor(rng.uniform(robot.lower.numpy(), robot.upper.numpy(), (6, 7)), dtype=dtype)
    pts = robot.body_points(q)
    assert pts.shape == (6, robot.num_points, 3) and pts.dtype == dtype
    frames = robot.link_frames(q, backend="pk")  # oracle frames
    k = 0
    for seg in WAM_BODY:
        T = frames[:, robot.frame_names.index(seg.link)]
        for s in np.linspace(0, 1, seg.points) if seg.points > 1 else [0.0]:
            local = torch.tensor(
                [*(np.array(seg.start) + s * (np.array(seg.end) - np.array(seg.start))), 1.0]
            )
            expect = (T @ local.to(dtype))[:, :3]
            tol = 1e-5 if dtype == torch.float32 else 1e-12
            assert torch.allclose(pts[:, k], expect, atol=tol)
            k += 1
    assert k == robot.num_points
    # segment ends sit on the frames they should: the upper arm ends at the elbow, the forearm at the wrist
    upper_end = pts[:, 1 + 9]
    elbow = frames[:, robot.frame_names.index("wam/link4"), :3, 3]
    assert torch.allclose(
        torch.linalg.vector_norm(upper_end - elbow, dim=-1), torch.full((6,), 0.045, dtype=dtype)
    )
    wrist = frames[:, robot.frame_names.index("wam/link6"), :3, 3]
    assert torch.allclose(pts[:, 1 + 10 + 1 + 9], wrist, atol=1e-5)
    assert torch.allclose(robot.body_points(q, backend="pk"), pts, atol=1e-5)


def test_points_vjp_equals_autograd(robot):
    torch.manual_seed(0)
    q = (torch.rand(3, 4, 7, dtype=torch.float64) * 2 - 1).requires_grad_(True)
    x, frames = robot.body_points_planar(q)  # (3, 3, 4, P)
    forces = torch.randn_like(x)
    (expect,) = torch.autograd.grad(x, q, forces)
    got = robot.points_vjp_planar(frames.detach(), x.detach(), forces)
    assert torch.allclose(got, expect, atol=1e-12)
    got2 = robot.points_vjp(frames.detach(), x.detach().movedim(0, -1), forces.movedim(0, -1))
    assert torch.allclose(got2, expect, atol=1e-12)


def test_bad_input(robot):
    with pytest.raises(ValueError, match="7 joints"):
        robot.body_points(torch.zeros(3, 6))
    with pytest.raises(ValueError, match="floating point"):
        robot.link_frames(torch.zeros(2, 7, dtype=torch.int64))
    with pytest.raises(TypeError):
        robot.link_frames(np.zeros((2, 7)))
    with pytest.raises(ValueError, match="backend"):
        robot.link_frames(torch.zeros(7), backend="nope")
    with pytest.raises(ValueError, match="radius"):
        BodySegment("wam/link3", (0, 0, 0), (0, 0, 1), -0.1)
    with pytest.raises(ValueError, match="unknown links"):
        ArmRobot.from_urdf(body=[BodySegment("nowhere", (0, 0, 0), (0, 0, 1), 0.1)])
    with pytest.raises(ValueError, match="not found"):
        ArmRobot.from_urdf("/no/such.urdf")


def test_body_from_config_mappings():
    robot = ArmRobot.from_urdf(
        body=[{"link": "wam/hand", "start": [0, 0, 0], "end": [0, 0, 0.1], "radius": 0.05, "points": 3}]
    )
    assert robot.num_points == 3
    pts = robot.body_points(torch.zeros(7, dtype=torch.float64))
    np.testing.assert_allclose(pts[:, 2].numpy(), [1.256, 1.306, 1.356], atol=1e-6)
    with pytest.raises(ValueError, match="lacks"):
        ArmRobot.from_urdf(body=[{"link": "wam/hand", "start": [0, 0, 0]}])
