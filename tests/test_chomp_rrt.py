"""The batched RRT-Connect initialiser (10.3.3) on worlds whose free space is known in closed form."""

import math

import pytest
import torch

from learch_torch.chomp import RRTConfig, counter_uniform, resample_path, rrt_connect, shortcut

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")

LO, HI = torch.zeros(2, dtype=torch.float64), torch.ones(2, dtype=torch.float64)


def wall_with_gap(q: torch.Tensor) -> torch.Tensor:
    """Free unless in the wall x in (0.4, 0.6) below y = 0.8 (the gap is at the top)."""
    return ~((q[:, 0] > 0.4) & (q[:, 0] < 0.6) & (q[:, 1] < 0.8))


def brute_free(path: torch.Tensor, is_free, per_segment: int = 200) -> torch.Tensor:
    """Every segment of every path sampled finely: ``(B, S, m) -> (B,)``."""
    s = torch.linspace(0, 1, per_segment, dtype=path.dtype).view(1, 1, -1, 1)
    pts = path[:, :-1, None] + s * (path[:, 1:, None] - path[:, :-1, None])
    B = path.shape[0]
    return is_free(pts.reshape(-1, path.shape[-1])).reshape(B, -1).all(1)


CFG = RRTConfig(max_iterations=600, step=0.1, resolution=0.005, shortcut_rounds=30, samples=41)


def test_paths_join_the_ends_through_free_space_and_batches_equal_single_problems():
    start = torch.tensor([[0.1, 0.1], [0.1, 0.5], [0.2, 0.3]], dtype=torch.float64)
    goal = torch.tensor([[0.9, 0.1], [0.3, 0.5], [0.8, 0.7]], dtype=torch.float64)
    seeds = torch.tensor([1, 2, 3])
    res = rrt_connect(start, goal, wall_with_gap, LO, HI, seeds=seeds, config=CFG)
    assert res.success.all() and res.path.shape == (3, 41, 2)
    assert torch.allclose(res.path[:, 0], start) and torch.allclose(res.path[:, -1], goal)
    assert brute_free(res.path, wall_with_gap).all()
    assert int(res.iterations[1]) == 0  # the second problem sees its goal directly
    # a detour through the gap at y >= 0.8 is at least the length of the two legs via (0.5, 0.8)
    legs = math.dist((0.1, 0.1), (0.4, 0.8)) + 0.2 + math.dist((0.6, 0.8), (0.9, 0.1))
    assert float(res.length[0]) >= legs - 1e-6 and float(res.length[0]) < 1.3 * legs
    for i in range(3):
        one = rrt_connect(
            start[i : i + 1], goal[i : i + 1], wall_with_gap, LO, HI, seeds=seeds[i : i + 1], config=CFG
        )
        assert torch.equal(one.path[0], res.path[i])


def test_an_enclosed_goal_is_reported_not_found():
    def box_around_goal(q):
        inside = (q - 0.8).abs().amax(1) < 0.1
        ring = ((q - 0.8).abs().amax(1) < 0.15) & ~inside
        return ~ring

    start = torch.tensor([[0.1, 0.1]], dtype=torch.float64)
    goal = torch.tensor([[0.8, 0.8]], dtype=torch.float64)
    res = rrt_connect(
        start, goal, box_around_goal, LO, HI, config=RRTConfig(max_iterations=200, step=0.1, resolution=0.005)
    )
    assert not bool(res.success[0]) and int(res.iterations[0]) == 200
    assert torch.allclose(res.path[0, -1], goal[0]) and torch.allclose(res.path[0, 0], start[0])


def test_shortcuts_never_lengthen_and_stay_free():
    # a zigzag through free space with no obstacles: shortcuts straighten it towards the chord
    t = torch.linspace(0, 1, 41, dtype=torch.float64)
    zig = torch.stack([t, 0.5 + 0.3 * torch.sign(torch.sin(12 * math.pi * t)) * (t * (1 - t)) * 4], -1)
    path = torch.stack([zig, zig.flip(0)])
    out = shortcut(path, lambda q: torch.ones(q.shape[0], dtype=torch.bool), torch.tensor([0, 1]), 40, 0.01)
    length = lambda p: (p[:, 1:] - p[:, :-1]).norm(dim=-1).sum(1)  # noqa: E731
    assert (length(out) <= length(path) + 1e-12).all() and (length(out) < 0.8 * length(path)).all()
    assert torch.equal(out[:, 0], path[:, 0]) and torch.equal(out[:, -1], path[:, -1])
    # a free detour over the wall, through the gap: shortcuts keep it free and never cut through the wall
    corners = torch.tensor([[[0.1, 0.1], [0.3, 0.95], [0.7, 0.95], [0.9, 0.1]]], dtype=torch.float64)
    detour = resample_path(corners, torch.tensor([4]), 41)
    assert brute_free(detour, wall_with_gap).all()
    short = shortcut(detour.expand(4, -1, -1), wall_with_gap, torch.arange(4), 40, 0.005)
    assert brute_free(short, wall_with_gap).all() and (length(short) <= length(detour) + 1e-12).all()
    assert (length(short) < length(detour) - 0.05).any()


def test_resampling_is_equal_arc_length_on_the_polyline():
    verts = torch.tensor([[[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [1.0, 2.0]]], dtype=torch.float64)
    out = resample_path(verts, torch.tensor([3]), 7)  # total length 3: a point every 0.5
    expect = torch.tensor([[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1], [1, 1.5], [1, 2]], dtype=torch.float64)
    assert torch.allclose(out[0], expect)


def test_counter_uniform_is_per_problem_and_uniform():
    u = counter_uniform(torch.arange(300), 4, (100,), torch.float64)
    assert (
        ((u > 0) & (u < 1)).all()
        and abs(float(u.mean()) - 0.5) < 0.01
        and abs(float(u.var()) - 1 / 12) < 0.005
    )
    assert torch.equal(counter_uniform(torch.tensor([7]), 4, (100,), torch.float64)[0], u[7])
    with pytest.raises(ValueError, match="integer tensor"):
        counter_uniform(torch.zeros(3), 0, (2,), torch.float64)
