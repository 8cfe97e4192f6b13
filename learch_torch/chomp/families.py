"""A harder generated family of household scenes: pillars, narrow shelves and windows, with end configurations.

Each layout is a scene of boxes plus target regions where the hand should end up (shelf cells, through a
window, behind a pillar, over the table). :func:`end_configurations` samples collision-free configurations whose
hand lies in those regions and keeps only those that an RRT connects to a common hub configuration by a path the
exact dense check accepts. Every pair of the kept configurations is then feasible by construction (through the
hub), whatever the planner under test makes of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from learch_torch.chomp.scene import Box, Scene

__all__ = ["Layout", "LAYOUTS", "layout", "end_configurations"]

LAYOUTS = ("pillar_shelf", "narrow_shelf", "window", "pillars_window")


@dataclass(frozen=True)
class Layout:
    """A generated scene and its hand target regions.

    Attributes:
        name: layout name and seed.
        scene: the boxes.
        regions: named axis-aligned target regions ``name -> (lower, upper)`` for the hand's centre (m).
    """

    name: str
    scene: Scene
    regions: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]]


def _slab(name: str, lo, hi) -> Box:
    return Box(
        name,
        tuple((a + b) / 2 for a, b in zip(lo, hi, strict=True)),
        tuple(b - a for a, b in zip(lo, hi, strict=True)),
    )


def _base(boxes: list[Box]) -> None:
    boxes.append(_slab("floor", (-0.6, -1.1, -0.80), (1.4, 1.1, -0.75)))
    boxes.append(_slab("pedestal", (-0.15, -0.15, -0.75), (0.15, 0.15, -0.02)))


def _shelf(boxes, regions, name, x0, x1, y0, depth, boards, side: int) -> None:
    """A shelf unit open towards the robot; ``side`` +1: to the left (+y), opening at y0; -1: to the right."""
    y1 = y0 + side * depth
    ylo, yhi = min(y0, y1), max(y0, y1)
    back = (y1 - side * 0.03, y1) if side > 0 else (y1, y1 + 0.03)
    top = boards[-1] + 0.03
    boxes.append(_slab(f"{name} back", (x0, min(back), -0.75), (x1, max(back), top)))
    boxes.append(_slab(f"{name} side near", (x0 - 0.03, ylo, -0.75), (x0, yhi, top)))
    boxes.append(_slab(f"{name} side far", (x1, ylo, -0.75), (x1 + 0.03, yhi, top)))
    for z in boards:
        boxes.append(_slab(f"{name} board {z:+.2f}", (x0, ylo, z - 0.015), (x1, yhi, z + 0.015)))
    for k, (za, zb) in enumerate(zip(boards[:-1], boards[1:], strict=True)):
        inner = (ylo + 0.08, yhi - 0.1) if side > 0 else (ylo + 0.1, yhi - 0.08)
        regions[f"{name} cell {k}"] = ((x0 + 0.1, inner[0], za + 0.09), (x1 - 0.1, inner[1], zb - 0.07))


def _table(boxes, regions, x0=0.35, x1=1.0, y0=-0.4, y1=0.35) -> None:
    boxes.append(_slab("table top", (x0, y0, -0.04), (x1, y1, 0.0)))
    for i, (x, y) in enumerate(
        [(x0 + 0.03, y0 + 0.03), (x0 + 0.03, y1 - 0.03), (x1 - 0.03, y0 + 0.03), (x1 - 0.03, y1 - 0.03)]
    ):
        boxes.append(_slab(f"table leg {i}", (x - 0.025, y - 0.025, -0.75), (x + 0.025, y + 0.025, -0.04)))
    regions["over table"] = ((x0 + 0.1, y0 + 0.1, 0.12), (x1 - 0.1, y1 - 0.1, 0.35))


def _window(boxes, regions, name, x, y0, y1, z0, z1, width=(-0.9, 0.9), height=(-0.05, 1.3)) -> None:
    """A wall at x (3 cm thick) with a window opening [y0, y1] x [z0, z1]."""
    t = 0.03
    boxes.append(_slab(f"{name} left", (x, y1, height[0]), (x + t, width[1], height[1])))
    boxes.append(_slab(f"{name} right", (x, width[0], height[0]), (x + t, y0, height[1])))
    boxes.append(_slab(f"{name} sill", (x, y0, height[0]), (x + t, y1, z0)))
    boxes.append(_slab(f"{name} lintel", (x, y0, z1), (x + t, y1, height[1])))
    regions[f"through {name}"] = ((x + 0.12, y0 + 0.08, z0 + 0.1), (x + 0.35, y1 - 0.08, z1 - 0.1))
    regions[f"before {name}"] = ((x - 0.35, width[0] + 0.3, 0.15), (x - 0.15, width[1] - 0.3, 0.9))


def layout(name: str, seed: int = 0) -> Layout:
    """One generated layout; ``seed`` jitters its dimensions (a few centimetres) and the pillars' places.

    Args:
        name: one of :data:`LAYOUTS`.
        seed: jitter seed.
    """
    if name not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {name!r}")
    rng = np.random.default_rng(seed)

    def j(scale: float = 0.03) -> float:
        return float(rng.uniform(-scale, scale))

    boxes: list[Box] = []
    regions: dict = {}
    _base(boxes)
    if name == "pillar_shelf":  # the scene: one thin pillar in front of a shelf to the left
        _table(boxes, regions)
        _shelf(boxes, regions, "shelf", 0.10 + j(), 0.70 + j(), 0.55 + j(), 0.32, [-0.2, 0.15, 0.5, 0.85], +1)
        px, py = 0.42 + j(0.05), 0.40 + j(0.03)
        boxes.append(_slab("pillar", (px - 0.03, py - 0.03, -0.75), (px + 0.03, py + 0.03, 1.3)))
        regions["beside pillar"] = ((0.35, 0.05, 0.3), (0.6, 0.25, 0.8))
    elif name == "narrow_shelf":  # a shelf ahead with boards 28 cm apart, a second shelf to the right
        x0 = 0.62 + j()
        boards = [-0.05 + j(0.02) + 0.28 * k for k in range(5)]
        boxes.append(_slab("shelf back", (x0 + 0.32, -0.45, -0.75), (x0 + 0.35, 0.45, boards[-1] + 0.03)))
        boxes.append(_slab("shelf side left", (x0, 0.42, -0.75), (x0 + 0.32, 0.45, boards[-1] + 0.03)))
        boxes.append(_slab("shelf side right", (x0, -0.45, -0.75), (x0 + 0.32, -0.42, boards[-1] + 0.03)))
        for z in boards:
            boxes.append(_slab(f"shelf board {z:+.2f}", (x0, -0.42, z - 0.015), (x0 + 0.32, 0.42, z + 0.015)))
        for k, (za, zb) in enumerate(zip(boards[:-1], boards[1:], strict=True)):
            regions[f"shelf cell {k}"] = ((x0 + 0.08, -0.3, za + 0.08), (x0 + 0.25, 0.3, zb - 0.07))
        _shelf(boxes, regions, "side shelf", 0.15 + j(), 0.65 + j(), -0.55 + j(), 0.3, [0.0, 0.3, 0.6], -1)
    elif name == "window":  # a wall ahead with a window, a small table before it
        _table(boxes, regions, x0=0.3, x1=0.55, y0=-0.35, y1=0.35)
        yc, zc = j(0.08), 0.5 + j(0.05)
        _window(boxes, regions, "window", 0.7 + j(), yc - 0.25, yc + 0.25, zc - 0.2, zc + 0.22)
        boxes.append(_slab("outside ledge", (0.73, -0.5, zc - 0.23), (1.1, 0.5, zc - 0.2)))
    else:  # pillars_window: two pillars in front of a wall with a window, a shelf to the left
        yc, zc = j(0.05), 0.55 + j(0.05)
        _window(boxes, regions, "window", 0.78 + j(), yc - 0.22, yc + 0.22, zc - 0.2, zc + 0.2)
        for k, py in enumerate((-0.32 + j(0.04), 0.3 + j(0.04))):
            px = 0.5 + j(0.04)
            boxes.append(_slab(f"pillar {k}", (px - 0.03, py - 0.03, -0.75), (px + 0.03, py + 0.03, 1.3)))
        _shelf(boxes, regions, "shelf", 0.0 + j(), 0.5 + j(), 0.6 + j(), 0.3, [-0.1, 0.25, 0.55, 0.85], +1)
        regions["between pillars"] = ((0.4, -0.15, 0.2), (0.6, 0.15, 0.8))
    return Layout(f"{name}/{seed}", Scene(tuple(boxes)), regions)


def end_configurations(
    planner, layout: Layout, count: int = 9, samples: int = 512, seed: int = 0, margin: float = 0.02
):
    """Sample end configurations for a layout: hand in its regions, collision-free, RRT-connected to a hub.

    Args:
        planner: an :class:`~learch_torch.chomp.ArmPlanner` built on ``layout.scene``.
        layout: the layout.
        count: configurations to return at most (the hub included).
        samples: random configurations pulled towards each region.
        seed: sampling seed.
        margin: clearance (m) every end configuration keeps from the boxes in the dense check.

    Returns:
        ``(names, configurations (K, m), hub_paths_ok (K,))``: names ``"<region> <i>"``, the configurations and
        whether the RRT path from the hub passed the dense check (all True: only those are returned). The hub
        itself is the first, named ``home``.
    """
    from learch_torch.chomp.planner import torch_threads

    with torch_threads(planner.thread_count()):  # threads may be auto (the plan_arm/bench_chomp default)
        return _end_configurations(planner, layout, count, samples, seed, margin)


def _end_configurations(planner, layout: Layout, count: int, samples: int, seed: int, margin: float):
    robot, checker = planner.robot, planner.checker
    g = torch.Generator().manual_seed(seed)
    lo, hi = robot.lower.double(), robot.upper.double()
    hand_frame = robot.frame_names.index("wam/hand")
    chosen, names = [], []
    per_region = max(1, math.ceil(3 * count / max(1, len(layout.regions))))  # spares for the RRT filter
    for region, (rlo, rhi) in layout.regions.items():
        rlo_t, rhi_t = torch.tensor(rlo, dtype=torch.float64), torch.tensor(rhi, dtype=torch.float64)
        # pull random configurations' palms to random points of the region, away from the boxes (a small
        # batched inverse kinematics by gradient steps on ||palm - target||^2 + potential of the clearances)
        target = rlo_t + (rhi_t - rlo_t) * torch.rand(samples, 3, generator=g, dtype=torch.float64)
        q = (
            lo + (hi - lo) * torch.rand(samples, robot.dof, generator=g, dtype=torch.float64)
        ).requires_grad_(True)
        opt = torch.optim.Adam([q], lr=0.05)
        for _ in range(150):
            frames = robot.link_frames(q)[:, hand_frame, :3, :]
            palm = frames[:, :, 3] + 0.09 * frames[:, :, 2]
            x, _ = robot.body_points_planar(q)
            d, _ = planner.field.sample(x)
            clearance = d - robot.radii(d)
            loss = ((palm - target) ** 2).sum(1) + 0.5 * torch.relu(0.05 - clearance).pow(2).sum(-1)
            opt.zero_grad()
            loss.sum().backward()
            opt.step()
            with torch.no_grad():
                q.copy_(torch.minimum(torch.maximum(q, lo), hi))
        q = q.detach()
        with torch.no_grad():
            frames = robot.link_frames(q)[:, hand_frame, :3, :]
            palm = frames[:, :, 3] + 0.09 * frames[:, :, 2]
        inside = ((palm >= rlo_t) & (palm <= rhi_t)).all(1)
        q = q[inside & planner.is_free(q.to(planner.dtype))]
        if q.shape[0]:
            q = q[checker.clearance(q) > margin]
        picked: list[torch.Tensor] = []
        for _ in range(min(per_region, q.shape[0])):  # farthest-point picks, for variety
            if not picked:
                picked.append(q[0])
                continue
            dist = torch.cdist(q, torch.stack(picked)).min(1).values
            picked.append(q[int(dist.argmax())])
        for i, p in enumerate(picked):
            chosen.append(p.to(planner.dtype))
            names.append(f"{region} {i}")
    home = torch.zeros(1, robot.dof, dtype=planner.dtype)  # the hub: the arm straight up
    if not bool(checker.check(home.unsqueeze(1).repeat(1, 2, 1)).success[0]):
        raise ValueError(f"layout {layout.name}: the hub configuration (all zeros) is in collision")
    chosen.insert(0, home[0])
    names.insert(0, "home")
    ends = torch.stack(chosen)
    # connect every configuration to the hub with the RRT, checked densely
    hub = ends[:1].expand(ends.shape[0] - 1, -1)
    seeds = torch.arange(ends.shape[0] - 1) + 1000 * seed
    import dataclasses

    from learch_torch.chomp.rrt import rrt_connect

    cfg = dataclasses.replace(planner.rrt, max_iterations=max(planner.rrt.max_iterations, 6000))
    res = rrt_connect(hub, ends[1:], planner.is_free, lo.to(hub), hi.to(hub), seeds=seeds, config=cfg)
    lengths = torch.full((res.path.shape[0],), res.path.shape[1], dtype=torch.int64)
    from learch_torch.chomp.rrt import resample_path

    dense = resample_path(res.path, lengths, 4 * res.path.shape[1])
    path_ok = res.success & checker.check(dense.double()).success
    keep = torch.cat([torch.ones(1, dtype=torch.bool), path_ok])
    kept = [i for i, k in enumerate(keep.tolist()) if k]
    # round-robin over the regions (the i-th pick of every region before any (i+1)-th), hub first
    order = sorted(kept, key=lambda i: (i > 0, int(names[i].rsplit(" ", 1)[1]) if i else 0, i))[:count]
    order.sort()
    ends = ends[order]
    names = [names[i] for i in order]
    return names, ends, torch.ones(len(names), dtype=torch.bool)
