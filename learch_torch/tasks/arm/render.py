"""Pictures of arm trajectories: one row per trajectory (the demonstration red, the learned plan green, the
loss-augmented plan orange), poses along it drawn from light (start) to full colour (end) among the scene's
boxes, two views, with a title, the legend, a colour bar of the time along a trajectory and a scale bar in
centimetres (the views draw ``pixels`` pixels per metre)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from learch_torch.tasks.common.render import ColourBar, Mark, Scale, frame

__all__ = ["BOX", "fade", "trajectories_picture"]

BOX = (190, 170, 150)  # RGB of the scene's boxes (chomp.render draws them in BGR (150, 170, 190))
NAMES = {(200, 40, 40): "demonstration", (40, 160, 40): "learned plan", (230, 140, 20): "loss-augmented plan"}
START = 0.55  # the first pose's share of white


def fade(rgb: Sequence[int], n: int) -> list[tuple[int, int, int]]:
    """``n`` BGR colours from ``rgb`` blended with white (the first pose) to ``rgb`` itself (the last)."""
    c = np.asarray(rgb, np.float64)[::-1]
    mix = np.linspace(START, 0.0, max(n, 1))[:, None]
    return [tuple(int(round(v)) for v in row) for row in mix * 255 + (1 - mix) * c]


def trajectories_picture(
    rows: Sequence[np.ndarray], labels: Sequence[tuple[tuple[int, int, int], str]], pixels: float
) -> np.ndarray:
    """The row pictures (RGB, equal widths) stacked, framed: title from the rows' labels, legend, colour bar
    (time along a trajectory) and scale bar.

    Args:
        rows: (h, w, 3) uint8 RGB picture per trajectory.
        labels: (RGB colour, label) per trajectory, as drawn.
        pixels: pixels per metre of the views.
    """
    body = np.concatenate(list(rows), axis=0)
    marks = [Mark(NAMES.get(tuple(rgb), label), tuple(rgb), "dot") for rgb, label in labels]
    marks.append(Mark("box (obstacle)", BOX, "square"))
    grey = (int(255 * START + 90 * (1 - START)),) * 3
    bar = ColourBar(
        0.0, 1.0, "pose along the trajectory", log=False, ends=("start", "end"), ramp=(grey, (90, 90, 90))
    )
    title = " | ".join(label for _, label in labels)
    return frame(body, title, marks, bar, Scale(pixels, "m"))
