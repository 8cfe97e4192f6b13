"""What every task's pictures share: the cost-map colouring and the annotations a reader needs without the docs.

A positive cost map is drawn log-scaled on the inferno colour scale, dark = cheap and bright = dear, between the
1st and 99th percentiles of its finite log costs; non-finite cells take the ends of the scale (NaN the cheap end).

:func:`frame` puts a drawn body between a title strip (above), a colour bar with its units (right) and a legend
strip (below) whose last item is a scale bar in cells or metres. The tasks' ``render.py`` modules draw the body
and describe its marks with :class:`Mark`, its colours with :class:`ColourBar` and its size with :class:`Scale`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = [
    "BACKGROUND",
    "ColourBar",
    "Mark",
    "Scale",
    "colour_bar",
    "cost_colours",
    "costmap_image",
    "frame",
    "bar_rows",
    "legend_row",
    "legend_strip",
    "log_range",
    "marker",
    "scale_colours",
    "scale_length",
    "text",
    "text_width",
    "title_strip",
    "wrap",
]

OUTLINE, BACKGROUND, TEXT, RULE = (0, 0, 0), (250, 250, 250), (20, 20, 20), (205, 205, 205)
FONT, FS = cv2.FONT_HERSHEY_SIMPLEX, 0.45
LINE = 20  # pixels per text line
SWATCH = 26  # pixels of a legend item's sample
MIN_WIDTH = 480  # pixels of a framed picture at least
BAR_COLUMNS = slice(4, 18)  # the colour scale's columns in a colour bar strip


def log_range(logc: np.ndarray) -> tuple[float, float]:
    """(lo, hi) of the colour scale: the 1st and 99th percentiles of the finite entries of ``logc`` (any shape);
    (0, 1) when none is finite."""
    finite = logc[np.isfinite(logc)]
    if not finite.size:
        return 0.0, 1.0
    lo, hi = np.percentile(finite, [1, 99])
    return float(lo), float(max(hi, lo + 1e-9))


def scale_colours(values: np.ndarray, lo: float, hi: float, cmap: int = cv2.COLORMAP_INFERNO) -> np.ndarray:
    """(..., 3) uint8 RGB colours of ``values`` scaled from [lo, hi] to the colour map's 0..255 (clipped; NaN
    takes the low end, +inf the high end)."""
    values = np.asarray(values, np.float64)
    scaled = np.clip((np.nan_to_num(values, nan=lo, posinf=hi, neginf=lo) - lo) / (hi - lo), 0, 1)
    levels = (255 * scaled).astype(np.uint8)
    bgr = cv2.applyColorMap(levels.reshape(-1, 1), cmap).reshape(*levels.shape, 3)
    return np.ascontiguousarray(bgr[..., ::-1])


def cost_colours(logc: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """(..., 3) uint8 RGB inferno colours of (...,) log costs scaled from [lo, hi] to [0, 1] (clipped)."""
    return scale_colours(logc, lo, hi)


def costmap_image(costs: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of a positive cost map, log-scaled (dark = cheap, bright = dear), one pixel
    per cell, without annotations."""
    logc = np.log(np.maximum(np.asarray(costs, np.float64), 1e-12))
    return cost_colours(logc, *log_range(logc))


# ---------------------------------------------------------------------------------------------- annotations
@dataclass(frozen=True)
class Mark:
    """One legend item.

    Attributes:
        label: what the mark means (``demonstration``, ``learned plan``, ``start``).
        colour: RGB.
        kind: how it is drawn: ``line`` (a path), ``dot``, ``ring``, ``square`` (a filled patch), ``star``,
            ``start`` or ``goal`` (the markers of :func:`marker`).
    """

    label: str
    colour: tuple[int, int, int]
    kind: str = "line"


@dataclass(frozen=True)
class ColourBar:
    """The colour scale of a picture.

    Attributes:
        lo, hi: the values at the scale's ends (log values when ``log``; the labels show ``exp`` of them).
        label: what the colour means, with its units (``learned cost per cell``).
        cmap: the OpenCV colour map (inferno: dark = low, bright = high).
        log: the values are logarithms (labels show the costs themselves).
        ends: labels of the ends instead of numbers (``("cheapest", "dearest")``), for per-panel scales.
        ramp: (low RGB, high RGB): a linear blend between two colours instead of ``cmap``.
    """

    lo: float
    hi: float
    label: str
    cmap: int = cv2.COLORMAP_INFERNO
    log: bool = True
    ends: tuple[str, str] | None = None
    ramp: tuple[tuple[int, int, int], tuple[int, int, int]] | None = None


@dataclass(frozen=True)
class Scale:
    """How long things are in the picture: ``pixels`` pixels per ``unit`` (``cell``, or ``m``)."""

    pixels: float
    unit: str = "cell"


def text(img: np.ndarray, s: str, org: tuple[int, int], colour=TEXT, fs: float = FS) -> None:
    """Write ``s`` with its baseline at ``org`` (in place)."""
    cv2.putText(img, s, org, FONT, fs, colour, 1, cv2.LINE_AA)


def text_width(s: str, fs: float = FS) -> int:
    """Pixels ``s`` takes at font scale ``fs``."""
    return int(cv2.getTextSize(s, FONT, fs, 1)[0][0])


def wrap(s: str, width: int) -> list[str]:
    """``s`` broken into lines of at most ``width`` pixels (at word boundaries; ``\\n`` starts a line)."""
    lines: list[str] = []
    for para in s.split("\n"):
        cur = ""
        for word in para.split(" "):
            trial = f"{cur} {word}".strip()
            if cur and text_width(trial) > width:
                lines.append(cur)
                cur = word
            else:
                cur = trial
        lines.append(cur)
    return lines


def title_strip(title: str, width: int) -> np.ndarray:
    """(h, width, 3) strip with ``title`` wrapped to the width."""
    lines = wrap(title, width - 16)
    head = np.full((len(lines) * LINE + 8, width, 3), BACKGROUND, np.uint8)
    for i, line in enumerate(lines):
        text(head, line, (8, (i + 1) * LINE))
    return head


def marker(img: np.ndarray, xy: tuple[int, int], kind: str, r: int, colour=(255, 255, 255)) -> None:
    """Draw a start (white disc with a green centre), goal (white square, red centre), ``dot``, ``ring``,
    ``square`` or ``star`` of radius ``r`` at pixel ``xy``, outlined in black (in place)."""
    x, y = int(xy[0]), int(xy[1])
    if kind == "start":
        cv2.circle(img, (x, y), r + 1, OUTLINE, -1, cv2.LINE_AA)
        cv2.circle(img, (x, y), r, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.circle(img, (x, y), max(1, r // 2), (40, 200, 40), -1, cv2.LINE_AA)
    elif kind == "goal":
        cv2.rectangle(img, (x - r - 1, y - r - 1), (x + r + 1, y + r + 1), OUTLINE, -1)
        cv2.rectangle(img, (x - r, y - r), (x + r, y + r), (255, 255, 255), -1)
        q = max(1, r // 2)
        cv2.rectangle(img, (x - q, y - q), (x + q, y + q), (220, 30, 30), -1)
    elif kind == "square":
        cv2.rectangle(img, (x - r - 1, y - r - 1), (x + r + 1, y + r + 1), OUTLINE, -1)
        cv2.rectangle(img, (x - r, y - r), (x + r, y + r), colour, -1)
    elif kind == "star":
        cv2.drawMarker(img, (x, y), OUTLINE, cv2.MARKER_STAR, 2 * r + 2, 4)
        cv2.drawMarker(img, (x, y), colour, cv2.MARKER_STAR, 2 * r + 2, 2)
    elif kind == "ring":
        cv2.circle(img, (x, y), r, OUTLINE, 4, cv2.LINE_AA)
        cv2.circle(img, (x, y), r, colour, 2, cv2.LINE_AA)
    else:
        cv2.circle(img, (x, y), r, colour, -1, cv2.LINE_AA)
        cv2.circle(img, (x, y), r, OUTLINE, 1, cv2.LINE_AA)


def _swatch(img: np.ndarray, x: int, y: int, mark: Mark) -> None:
    if mark.kind == "line":
        cv2.line(img, (x, y), (x + SWATCH, y), OUTLINE, 6, cv2.LINE_AA)
        cv2.line(img, (x, y), (x + SWATCH, y), mark.colour, 4, cv2.LINE_AA)
    else:
        marker(img, (x + SWATCH // 2, y), mark.kind, 6, mark.colour)


def scale_length(pixels_per_unit: float, longest: float = 120.0) -> float:
    """The longest 1, 2 or 5 x 10^k units whose bar is at most ``longest`` pixels (at least one pixel)."""
    most = longest / max(pixels_per_unit, 1e-12)
    k = math.floor(math.log10(most))
    for m in (5, 2, 1):
        if m * 10.0**k <= most:
            return m * 10.0**k
    return 10.0**k


def _scale_label(length: float, unit: str) -> str:
    if unit == "m" and length < 1:
        return f"{length * 100:g} cm"
    if unit == "cell":
        return f"{length:g} cell" + ("" if length == 1 else "s")
    return f"{length:g} {unit}"


def _scale_item(scale: Scale) -> tuple[int, str, int]:
    length = scale_length(scale.pixels)
    bar = max(1, round(length * scale.pixels))
    label = _scale_label(length, scale.unit)
    return bar, label, bar + 8 + text_width(label)


def legend_row(r: int) -> int:
    """Pixel row of the centre of legend row ``r``, from the top of the legend strip (its rule); the first
    item's sample is centred at column ``8 + SWATCH // 2``."""
    return 1 + r * (LINE + 6) + LINE // 2 + 6


def legend_strip(marks: Sequence[Mark], width: int, scale: Scale | None = None) -> np.ndarray:
    """(h, width, 3) strip: a one-pixel rule (``RULE``), then a sample and label per mark and the scale bar,
    wrapped into rows (row ``r`` centred at :func:`legend_row`)."""
    items: list[tuple[int, Mark | Scale]] = [(SWATCH + 6 + text_width(m.label), m) for m in marks]
    if scale is not None:
        items.append((_scale_item(scale)[2], scale))
    rows: list[list[tuple[int, Mark | Scale]]] = [[]]
    used = 8
    for w, item in items:
        if rows[-1] and used + w > width - 8:
            rows.append([])
            used = 8
        rows[-1].append((w, item))
        used += w + 14
    strip = np.full((len(rows) * (LINE + 6) + 7, width, 3), BACKGROUND, np.uint8)
    strip[0] = RULE  # the rule between the picture and its legend
    for r, row in enumerate(rows):
        x, y = 8, legend_row(r)
        for w, item in row:
            if isinstance(item, Mark):
                _swatch(strip, x, y, item)
                text(strip, item.label, (x + SWATCH + 6, y + 5))
            else:
                bar, label, _ = _scale_item(item)
                cv2.rectangle(strip, (x, y - 3), (x + bar, y + 3), OUTLINE, -1)
                cv2.line(strip, (x, y - 7), (x, y + 7), OUTLINE, 1)
                cv2.line(strip, (x + bar, y - 7), (x + bar, y + 7), OUTLINE, 1)
                text(strip, label, (x + bar + 8, y + 5))
            x += w + 14
    return strip


def _bar_label(bar: ColourBar, frac: float) -> str:
    if bar.ends is not None:
        return bar.ends[1] if frac == 0 else bar.ends[0] if frac == 1 else ""
    value = bar.hi + frac * (bar.lo - bar.hi)
    return f"{math.exp(value) if bar.log else value:.3g}"


def bar_rows(height: int, bar: ColourBar) -> tuple[int, int]:
    """(first, last) pixel rows of the colour scale in :func:`colour_bar`'s strip (columns ``BAR_COLUMNS``):
    the first row has the colour of ``hi``, the last that of ``lo``."""
    top = 10 + 16 * len(wrap(bar.label, 96))
    return top, max(height, top + 40) - 9


def colour_bar(height: int, bar: ColourBar) -> np.ndarray:
    """(height, w, 3) strip: the colour scale (high at the top, low at the bottom; :func:`bar_rows`), tick
    labels and the meaning of the colour (wrapped above the scale); taller than ``height`` if that is short."""
    ticks = [_bar_label(bar, f) for f in (0.0, 0.5, 1.0)]
    words = wrap(bar.label, 96)
    width = max(26 + max(text_width(t, 0.4) for t in ticks), 8 + max(text_width(w, 0.4) for w in words))
    top, last = bar_rows(height, bar)
    height, bottom = last + 9, last + 1
    out = np.full((height, width, 3), BACKGROUND, np.uint8)
    for i, w in enumerate(words):
        text(out, w, (2, 14 + 16 * i), fs=0.4)
    n = max(2, bottom - top)
    ramp = np.linspace(1.0, 0.0, n)[:, None] * np.ones((1, 14))
    if bar.ramp is None:
        out[top : top + n, BAR_COLUMNS] = scale_colours(ramp, 0.0, 1.0, bar.cmap)
    else:
        low, high = (np.asarray(c, np.float64) for c in bar.ramp)
        out[top : top + n, BAR_COLUMNS] = np.round(low + ramp[..., None] * (high - low)).astype(np.uint8)
    cv2.rectangle(out, (3, top - 1), (18, top + n), OUTLINE, 1)
    for frac, label in zip((0.0, 0.5, 1.0), ticks, strict=True):
        y = int(top + frac * (n - 1))
        if label:
            cv2.line(out, (18, y), (22, y), OUTLINE, 1)
            text(out, label, (24, min(height - 3, max(top + 8, y + 4))), fs=0.4)
    return out


def frame(
    body: np.ndarray,
    title: str,
    marks: Sequence[Mark],
    bar: ColourBar | None = None,
    scale: Scale | None = None,
) -> np.ndarray:
    """(h, w, 3) uint8 RGB: ``title`` above, ``body`` with the colour ``bar`` at its right, the legend of
    ``marks`` and the ``scale`` bar below."""
    body = np.asarray(body, np.uint8)
    h = body.shape[0]
    cols = [np.full((h, 6, 3), BACKGROUND, np.uint8), body, np.full((h, 6, 3), BACKGROUND, np.uint8)]
    if bar is not None:
        strip = colour_bar(h, bar)
        if strip.shape[0] > h:  # a body lower than the bar: pad it
            pad = np.full((strip.shape[0] - h, 1, 3), BACKGROUND, np.uint8)
            cols = [np.concatenate([c, np.repeat(pad, c.shape[1], 1)]) for c in cols]
        cols.append(strip)
    middle = np.concatenate(cols, axis=1)
    if middle.shape[1] < MIN_WIDTH:  # room for the title and the legend
        pad = np.full((middle.shape[0], MIN_WIDTH - middle.shape[1], 3), BACKGROUND, np.uint8)
        middle = np.concatenate([middle, pad], axis=1)
    width = middle.shape[1]
    parts = [title_strip(title, width), middle, legend_strip(marks, width, scale)]
    return np.ascontiguousarray(np.concatenate(parts, axis=0))
