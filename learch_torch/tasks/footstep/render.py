"""Pictures of footstep decisions (thesis Fig. 6.3) and step sequences (Fig. 6.4), as (H, W, 3) uint8 RGB.

The terrain is drawn hill-shaded in grey; the learned cost over the candidate square is painted from blue
(cheap) to red (dear) on a log scale; the current stance is a red quadrilateral with the swing foot ringed;
the desired foothold is purple, the predicted one green and the loss-augmented one blue. Every picture carries
a title, the legend of these marks, the colour bar of the costs and a scale bar in centimetres
(:func:`learch_torch.tasks.common.render.frame`).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from learch_torch.tasks.common.render import ColourBar, Mark, Scale, frame

RED, PURPLE, GREEN, BLUE, WHITE = (
    (230, 30, 30),
    (170, 60, 220),
    (40, 220, 60),
    (40, 110, 255),
    (255, 255, 255),
)
POLYGON = (0, 1, 3, 2)  # LH, LF, RF, RH: the stance outline


class View:
    """A window of a board drawn at ``scale`` pixels per cell.

    Args:
        heights: (H, W) heights (m).
        cell_size: metres per cell.
        centre: (2,) window centre (map frame, m).
        half: window half-size (m).
        scale: pixels per cell.
    """

    def __init__(
        self, heights: np.ndarray, cell_size: float, centre: np.ndarray, half: float, scale: int = 6
    ):
        self.cs, self.scale = cell_size, scale
        h, w = heights.shape
        n = int(round(half / cell_size))
        c = np.round(np.asarray(centre) / cell_size).astype(int)
        self.c0, self.r0 = (
            int(np.clip(c[0] - n, 0, max(w - 2 * n, 0))),
            int(np.clip(c[1] - n, 0, max(h - 2 * n, 0))),
        )
        crop = heights[self.r0 : self.r0 + 2 * n, self.c0 : self.c0 + 2 * n].astype(np.float64)
        gy, gx = np.gradient(crop, cell_size)
        shade = np.clip(0.6 + 0.8 * (gx * 0.6 - gy * 0.6) / np.sqrt(1 + gx**2 + gy**2), 0, 1)
        span = max(float(crop.max() - crop.min()), 1e-3)
        grey = 0.35 + 0.45 * (crop - crop.min()) / span
        g = (255 * np.clip(0.5 * grey + 0.5 * shade * grey * 1.6, 0, 1)).astype(np.uint8)
        self.base = cv2.resize(
            np.repeat(g[..., None], 3, -1), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST
        )

    def px(self, points: np.ndarray) -> np.ndarray:
        """(K, 2) int32 pixel (x, y) of map points (K, 2)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2) / self.cs - [self.c0, self.r0]
        return np.round((p + 0.5) * self.scale).astype(np.int32)

    def image(self) -> np.ndarray:
        return self.base.copy()


def log_cost_range(costs: np.ndarray) -> tuple[float, float]:
    """(lo, hi) of the colour scale of one decision: the 2nd and 98th percentiles of its log costs."""
    lo, hi = np.percentile(np.log(np.maximum(np.asarray(costs, dtype=np.float64), 1e-12)), [2, 98])
    return float(lo), float(max(hi, lo + 1e-9))


def paint_costs(
    img: np.ndarray, view: View, candidates: np.ndarray, costs: np.ndarray, alpha: float = 0.7
) -> None:
    """Paint candidates (M, 2) by their costs (M,), log-scaled, blue (cheap) to red (dear), in place."""
    logc = np.log(np.maximum(np.asarray(costs, dtype=np.float64), 1e-12))
    lo, hi = log_cost_range(costs)
    v = np.clip((logc - lo) / max(hi - lo, 1e-9), 0, 1)
    colors = cv2.applyColorMap((255 * v).astype(np.uint8).reshape(-1, 1), cv2.COLORMAP_JET)[:, 0, ::-1]
    half = max(1, view.scale // 2 + 1)
    off = np.arange(-half, half + 1)
    px = view.px(candidates)  # (M, 2) pixel x, y
    xs = (px[:, None, None, 0] + off[None, None, :]).repeat(len(off), 1)  # (M, S, S)
    ys = (px[:, None, None, 1] + off[None, :, None]).repeat(len(off), 2)
    keep = (xs >= 0) & (xs < img.shape[1]) & (ys >= 0) & (ys < img.shape[0])
    col = np.broadcast_to(colors[:, None, None, :], (*xs.shape, 3))[keep].astype(np.float64)
    ys, xs = ys[keep], xs[keep]
    img[ys, xs] = (alpha * col + (1 - alpha) * img[ys, xs]).astype(np.uint8)


def draw_stance(img: np.ndarray, view: View, stance: np.ndarray, foot: int | None, color=RED) -> None:
    """The stance outline (4, 2) with a dot per foot and the swing ``foot`` ringed, in place."""
    pts = view.px(np.asarray(stance)[list(POLYGON)])
    cv2.polylines(img, [pts.reshape(-1, 1, 2)], True, color, 2, cv2.LINE_AA)
    for j, p in enumerate(view.px(stance)):
        cv2.circle(img, tuple(int(v) for v in p), view.scale, color, -1, cv2.LINE_AA)
        if j == foot:
            cv2.circle(img, tuple(int(v) for v in p), 2 * view.scale, WHITE, 2, cv2.LINE_AA)


def draw_point(img: np.ndarray, view: View, point: np.ndarray | None, color, radius: float = 1.2) -> None:
    if point is not None:
        p = tuple(int(v) for v in view.px(point)[0])
        cv2.circle(img, p, int(radius * view.scale), color, -1, cv2.LINE_AA)
        cv2.circle(img, p, int(radius * view.scale), (0, 0, 0), 1, cv2.LINE_AA)


def legend(desired: bool, predicted: bool, augmented: bool, ring: bool = True) -> list[Mark]:
    """The marks of a footstep picture: stance, swing foot, and the footholds drawn."""
    marks = [Mark("stance", RED, "dot")] + ([Mark("swing foot", WHITE, "ring")] if ring else [])
    shown = (
        (desired, "demonstrated foothold", PURPLE),
        (predicted, "learned foothold", GREEN),
        (augmented, "loss-augmented foothold", BLUE),
    )
    return marks + [Mark(label, colour, "dot") for on, label, colour in shown if on]


def decision_picture(
    heights: np.ndarray,
    cell_size: float,
    stance: np.ndarray,
    foot: int,
    candidates: np.ndarray,
    costs: np.ndarray,
    desired: np.ndarray | None = None,
    predicted: np.ndarray | None = None,
    augmented: np.ndarray | None = None,
    scale: int = 6,
    title: str = "footstep decision",
) -> np.ndarray:
    """Fig. 6.3: terrain with stance and footholds | the same with the cost region painted, framed with the
    title, legend, colour bar (learned cost of a foothold) and scale bar; (h, w, 3) uint8 RGB."""
    centre = (np.asarray(stance).mean(0) + np.asarray(candidates).mean(0)) / 2
    view = View(heights, cell_size, centre, 0.3, scale)
    panels = []
    for with_costs in (False, True):
        img = view.image()
        if with_costs:
            paint_costs(img, view, candidates, costs)
        draw_stance(img, view, stance, foot)
        draw_point(img, view, augmented, BLUE, 0.9)
        draw_point(img, view, desired, PURPLE)
        draw_point(img, view, predicted, GREEN)
        panels.append(img)
    body = np.concatenate([panels[0], np.full((panels[0].shape[0], 6, 3), 250, np.uint8), panels[1]], axis=1)
    marks = legend(desired is not None, predicted is not None, augmented is not None)
    bar = ColourBar(*log_cost_range(costs), "learned cost of a foothold (log scale)", cv2.COLORMAP_JET)
    head = f"{title}: terrain (left), learned costs of the candidate footholds (right)"
    return frame(body, head, marks, bar, Scale(scale / cell_size, "m"))


def sequence_picture(
    heights: np.ndarray,
    cell_size: float,
    stances: np.ndarray,
    footholds: np.ndarray,
    candidates: np.ndarray | None = None,
    costs: Sequence[np.ndarray] | None = None,
    expert: np.ndarray | None = None,
    scale: int = 4,
    title: str = "footstep sequence",
) -> np.ndarray:
    """Fig. 6.4: the predicted steps (green, numbered stance outlines) over the terrain | with each step's cost
        region; the expert's footholds from the same start in purple; framed with the title, legend, colour bar and
    scale bar. Returns (h, w, 3) uint8 RGB.

        Args:
            stances: (K, 4, 2) stance before each step.
            footholds: (K, 2) predicted footholds.
            candidates: (K, M, 2) candidate squares; costs: K arrays (M,) of learned costs.
            expert: (K, 2) the expert's footholds.
    """
    pts = np.concatenate([stances.reshape(-1, 2), footholds.reshape(-1, 2)])
    lo, hi = pts.min(0) - 0.12, pts.max(0) + 0.12
    half = float(max(hi - lo) / 2)
    view = View(heights, cell_size, (lo + hi) / 2, half, scale)
    panels = []
    for with_costs in (False, True):
        img = view.image()
        if with_costs and candidates is not None and costs is not None:
            for cand, c in zip(candidates, costs, strict=True):
                paint_costs(img, view, cand, c, alpha=0.5)
        draw_stance(img, view, stances[0], None, RED)
        if expert is not None:
            for p in expert:
                draw_point(img, view, p, PURPLE, 1.0)
        for p in footholds:
            draw_point(img, view, p, GREEN, 1.0)
        panels.append(img)
    body = np.concatenate([panels[0], np.full((panels[0].shape[0], 6, 3), 250, np.uint8), panels[1]], axis=1)
    marks = legend(expert is not None, True, False, ring=False)
    bar = ColourBar(
        0.0, 1.0, "learned cost of a foothold, per step", cv2.COLORMAP_JET, False, ("cheapest", "dearest")
    )
    head = f"{title}: {len(footholds)} learned steps (left), each step's learned costs (right)"
    return frame(body, head, marks, bar, Scale(scale / cell_size, "m"))
