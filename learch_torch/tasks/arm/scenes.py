"""Generated household scenes for the arm task: the benchmark's table, shelf and cupboard, moved about.

Each scene is :func:`learch_torch.chomp.household_scene`'s layout with the table, the shelf unit and the
cupboard shifted by a few centimetres, the cupboard door opened by 55-90 degrees and, in some scenes, a box
standing on the table. End configurations are the benchmark's 15 (``conf/arm/wam.yaml``) with small random
joint offsets, kept where the dense check finds them clear of the scene by 2 cm.
"""

from __future__ import annotations

import math

import numpy as np

from learch_torch.chomp.scene import Box, Scene

__all__ = ["HOUSEHOLD_CONFIGURATIONS", "generated_scene"]

# the 15 end configurations of the CHOMP benchmark (conf/arm/wam.yaml), rad
HOUSEHOLD_CONFIGURATIONS: dict[str, list[float]] = {
    "home": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    "table_near": [0.24, 0.857, -0.39, 2.343, -1.367, -0.293, 0.306],
    "table_far": [0.312, 1.419, -1.136, 0.697, -2.098, -1.278, -0.896],
    "table_left": [0.514, 0.905, -0.153, 1.891, -2.804, -0.371, -0.077],
    "table_right": [-0.423, 0.873, -0.187, 2.059, -2.183, -0.247, 0.018],
    "table_side": [0.555, 1.414, -0.769, 2.02, -2.843, 1.469, 0.091],
    "shelf_low": [0.635, 1.735, 0.613, 1.434, -0.965, -1.102, -0.184],
    "shelf_mid": [0.458, 1.229, 0.893, 1.759, -0.683, -0.796, 0.065],
    "shelf_high": [0.52, 0.708, 0.775, 1.431, -1.072, -0.412, -0.168],
    "shelf_top": [1.04, 0.635, -0.499, 0.308, -1.926, -0.856, -0.097],
    "cupboard_low": [-0.522, 0.925, -0.712, 1.736, -2.407, 0.803, 0.238],
    "cupboard_high": [-0.666, 0.595, -0.483, 1.176, -1.583, 0.476, -0.573],
    "handover": [0.722, 0.612, -0.562, 2.436, -2.913, 1.335, -0.113],
    "side_low": [-1.634, 1.833, 0.106, 1.363, -2.062, 0.117, -0.232],
    "high_front": [0.551, -0.128, -0.446, 1.674, -1.908, 0.086, -0.085],
}


def _slab(name: str, lo, hi) -> Box:
    center = tuple((a + b) / 2 for a, b in zip(lo, hi, strict=True))
    size = tuple(b - a for a, b in zip(lo, hi, strict=True))
    return Box(name, center, size)


def household_layout(
    table: tuple[float, float] = (0.0, 0.0),
    shelf: tuple[float, float] = (0.0, 0.0),
    cupboard: tuple[float, float] = (0.0, 0.0),
    door_deg: float = 80.0,
    table_box: tuple[float, float, float, float, float] | None = None,
) -> Scene:
    """The household scene with its furniture shifted (m): all zeros and 80 degrees is the benchmark's scene.

    Args:
        table, shelf, cupboard: (dx, dy) shifts.
        door_deg: the cupboard door's opening angle.
        table_box: ``(x, y, sx, sy, h)`` a box standing on the table top (centre, footprint, height), or None.
    """
    b = []
    tx, ty = table
    b.append(_slab("table top", (0.35 + tx, -0.40 + ty, -0.04), (1.00 + tx, 0.35 + ty, 0.0)))
    for i, (x, y) in enumerate([(0.38, -0.37), (0.38, 0.32), (0.97, -0.37), (0.97, 0.32)]):
        x, y = x + tx, y + ty
        b.append(_slab(f"table leg {i}", (x - 0.025, y - 0.025, -0.75), (x + 0.025, y + 0.025, -0.04)))
    if table_box is not None:
        x, y, sx, sy, h = table_box
        b.append(Box("table object", (x, y, h / 2), (sx, sy, h)))
    b.append(_slab("floor", (-0.6, -1.0, -0.80), (1.4, 1.0, -0.75)))
    b.append(_slab("pedestal", (-0.15, -0.15, -0.75), (0.15, 0.15, -0.02)))
    sx, sy = shelf
    b.append(_slab("shelf back", (0.10 + sx, 0.84 + sy, -0.75), (0.70 + sx, 0.87 + sy, 1.10)))
    b.append(_slab("shelf side near", (0.07 + sx, 0.55 + sy, -0.75), (0.10 + sx, 0.87 + sy, 1.10)))
    b.append(_slab("shelf side far", (0.70 + sx, 0.55 + sy, -0.75), (0.73 + sx, 0.87 + sy, 1.10)))
    for z in (-0.20, 0.15, 0.50, 0.85):
        b.append(
            _slab(
                f"shelf board {z:+.2f}", (0.10 + sx, 0.55 + sy, z - 0.015), (0.70 + sx, 0.84 + sy, z + 0.015)
            )
        )
    b.append(_slab("shelf top", (0.07 + sx, 0.55 + sy, 1.10), (0.73 + sx, 0.87 + sy, 1.13)))
    cx, cy = cupboard
    b.append(_slab("cupboard back", (0.20 + cx, -0.88 + cy, 0.30), (0.70 + cx, -0.85 + cy, 0.95)))
    b.append(_slab("cupboard bottom", (0.20 + cx, -0.88 + cy, 0.30), (0.70 + cx, -0.55 + cy, 0.33)))
    b.append(_slab("cupboard top", (0.20 + cx, -0.88 + cy, 0.92), (0.70 + cx, -0.55 + cy, 0.95)))
    b.append(_slab("cupboard side near", (0.17 + cx, -0.88 + cy, 0.30), (0.20 + cx, -0.55 + cy, 0.95)))
    b.append(_slab("cupboard side far", (0.70 + cx, -0.88 + cy, 0.30), (0.73 + cx, -0.55 + cy, 0.95)))
    b.append(_slab("cupboard shelf", (0.20 + cx, -0.85 + cy, 0.615), (0.70 + cx, -0.55 + cy, 0.645)))
    opened = math.radians(door_deg)
    w, t = 0.53, 0.03
    dx, dy = 0.73 + cx - math.cos(opened) * w / 2, -0.55 + cy + math.sin(opened) * w / 2
    b.append(Box("cupboard door", (dx, dy, 0.625), (w, t, 0.63), -opened))
    return Scene(tuple(b))


def generated_scene(rng: np.random.Generator) -> tuple[Scene, dict]:
    """A random household layout and its parameters (JSON-able)."""
    params: dict = {
        "table": [float(v) for v in rng.uniform(-0.06, 0.06, 2)],
        "shelf": [float(rng.uniform(-0.06, 0.06)), float(rng.uniform(-0.03, 0.05))],
        "cupboard": [float(rng.uniform(-0.05, 0.05)), float(rng.uniform(-0.05, 0.03))],
        "door_deg": float(rng.uniform(55.0, 90.0)),
        "table_box": None,
    }
    if rng.random() < 0.5:
        params["table_box"] = [
            float(rng.uniform(0.62, 0.85)),
            float(rng.uniform(-0.25, 0.2)),
            float(rng.uniform(0.08, 0.16)),
            float(rng.uniform(0.08, 0.16)),
            float(rng.uniform(0.10, 0.22)),
        ]
    tb = params["table_box"]
    scene = household_layout(
        tuple(params["table"]),
        tuple(params["shelf"]),
        tuple(params["cupboard"]),
        params["door_deg"],
        None if tb is None else tuple(tb),
    )
    return scene, params
