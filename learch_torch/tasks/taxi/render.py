"""Pictures of taxi trips on the road network: every segment coloured by its learned cost per kilometre (log
scale, inferno: dark = cheap, bright = dear), the demonstrated trip (cyan), the learned most likely path (green)
and the destination (red), with a title, the legend, the colour bar and a scale bar in kilometres."""

from __future__ import annotations

import cv2
import numpy as np

from learch_torch.tasks.common.render import ColourBar, Mark, Scale, frame, log_range, scale_colours

__all__ = ["network_picture"]

TRIP, PATH, DESTINATION, PANEL = (0, 200, 255), (0, 180, 0), (255, 0, 0), (236, 236, 236)


def network_picture(
    xy: np.ndarray,
    tail: np.ndarray,
    head: np.ndarray,
    length: np.ndarray,
    costs: np.ndarray,
    trip: np.ndarray,
    path: np.ndarray | None,
    size: int = 400,
    title: str = "learned costs of the road network",
) -> np.ndarray:
    """The network picture, ``size`` x ``size`` pixels inside the frame.

    Args:
        xy: (n, 2) intersection positions (km); tail, head: (E,) segment ends; length: (E,) km.
        costs: (E,) learned segment costs (coloured per km; non-positive costs take the cheap end).
        trip: node ids of the demonstrated trip (its last node is the destination; without ``path``: the
            query's trip so far).
        path: node ids of the learned most likely path, or None.
    """
    lo, hi = xy.min(0), xy.max(0)
    span = np.maximum(hi - lo, 1e-9)
    px = ((xy - lo) / span * (size - 40) + 20).astype(int)
    img = np.full((size, size, 3), PANEL, np.uint8)
    logc = np.log(np.maximum(np.asarray(costs, float) / np.maximum(length, 1e-9), 1e-12))
    bounds = log_range(logc)
    colours = scale_colours(logc, *bounds)
    for u, v, c in zip(tail, head, colours, strict=True):
        cv2.line(img, tuple(px[u]), tuple(px[v]), tuple(int(x) for x in c), 2)
    for nodes, col, w in ((trip, TRIP, 5), (path, PATH, 2)):
        if nodes is not None:
            for a, b in zip(nodes[:-1], nodes[1:], strict=True):
                cv2.line(img, tuple(px[a]), tuple(px[b]), col, w)
    cv2.circle(img, tuple(px[trip[-1]]), 6, DESTINATION, -1)
    marks = [Mark("demonstrated trip" if path is not None else "trip so far", TRIP)]
    marks += [Mark("learned most likely path", PATH)] if path is not None else []
    marks.append(Mark("destination", DESTINATION, "dot"))
    bar = ColourBar(*bounds, "learned cost per km (log scale)")
    return frame(img, title, marks, bar, Scale(float((size - 40) / span.max()), "km"))
