"""Handwriting-like letters: OpenCV's Hershey fonts (the script faces among them) drawn with a writer's stroke
width and slant, then a random affine map and an elastic distortion (a smoothed random displacement field, as
Simard et al. 2003 distort digits), cropped to the ink and normalised to 16 x 8 binary pixels as Taskar's OCR
letters are. The same normalisation cuts the letters out of a word image for ``learch-predict``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import gaussian_filter, map_coordinates

HEIGHT, WIDTH = 16, 8  # Taskar's letter images: 16 rows, 8 columns
ALPHABET = "abcdefghijklmnopqrstuvwxyz"
CANVAS = 64  # the side of the canvas a letter is drawn on before it is normalised
# the faces a writer draws with; the two script faces (handwriting-like) are drawn twice as often
FACES = (
    cv2.FONT_HERSHEY_SCRIPT_SIMPLEX,
    cv2.FONT_HERSHEY_SCRIPT_COMPLEX,
    cv2.FONT_HERSHEY_SCRIPT_SIMPLEX,
    cv2.FONT_HERSHEY_SCRIPT_COMPLEX,
    cv2.FONT_HERSHEY_SIMPLEX,
    cv2.FONT_HERSHEY_COMPLEX,
    cv2.FONT_HERSHEY_DUPLEX,
    cv2.FONT_HERSHEY_PLAIN,
)


@dataclass(frozen=True)
class Writer:
    """One writer's style, shared by the letters of a word.

    Attributes:
        face: the Hershey face (cv2.FONT_HERSHEY_*).
        stroke: stroke width in canvas pixels (1-3).
        slant: horizontal shear of the writer (negative: leaning right).
    """

    face: int
    stroke: int
    slant: float

    @classmethod
    def draw(cls, rng: np.random.Generator) -> Writer:
        """A random writer."""
        return cls(
            int(FACES[rng.integers(len(FACES))]), int(rng.integers(1, 4)), float(rng.uniform(-0.35, 0.1))
        )


def letter_canvas(
    letter: str, writer: Writer, rng: np.random.Generator, distortion: float = 1.0
) -> np.ndarray:
    """(CANVAS, CANVAS) uint8 picture of one letter (255 ink on 0): the writer's face, stroke and slant, a
    random rotation, scale and shear, and an elastic displacement of ``distortion`` x 24 canvas pixels at most
    (smoothed over 4 pixels)."""
    s = CANVAS
    img = np.zeros((s, s), np.uint8)
    (w, h), _ = cv2.getTextSize(letter, writer.face, 1.6, writer.stroke)
    cv2.putText(img, letter, ((s - w) // 2, (s + h) // 2), writer.face, 1.6, 255, writer.stroke, cv2.LINE_AA)
    affine = cv2.getRotationMatrix2D(
        (s / 2, s / 2), float(rng.normal(0.0, 6.0)), float(rng.uniform(0.85, 1.15))
    )
    affine[0, 1] += writer.slant + float(rng.normal(0.0, 0.08))
    img = cv2.warpAffine(img, affine, (s, s))
    if distortion > 0:
        sigma, alpha = 4.0, 6.0 * distortion
        dx = gaussian_filter(rng.uniform(-1, 1, (s, s)), sigma) * alpha * sigma
        dy = gaussian_filter(rng.uniform(-1, 1, (s, s)), sigma) * alpha * sigma
        rows, cols = np.mgrid[0:s, 0:s]
        img = map_coordinates(img.astype(np.float32), [rows + dy, cols + dx], order=1).clip(0, 255)
    return img.astype(np.uint8)


def normalise(ink: np.ndarray, threshold: float = 0.3) -> np.ndarray:
    """(16, 8) uint8 0/1 letter from a grey picture (larger = more ink): cropped to its ink, padded to the 2:1
    aspect of the letter box (centred), resized by area and binarised at ``threshold`` of full ink.

    An empty picture gives an empty letter."""
    ink = np.asarray(ink, np.float32)
    ink = ink / max(float(ink.max()), 1e-6)
    rows, cols = np.nonzero(ink > threshold)
    if rows.size == 0:
        return np.zeros((HEIGHT, WIDTH), np.uint8)
    crop = ink[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1]
    h, w = crop.shape
    want_w = max(w, (h + 1) // 2)
    want_h = max(h, 2 * want_w)
    ph, pw = want_h - h, want_w - w
    crop = np.pad(crop, ((ph // 2, ph - ph // 2), (pw // 2, pw - pw // 2)))
    small = cv2.resize(crop, (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA)
    return (small > threshold).astype(np.uint8)


def render_letters(word: str, rng: np.random.Generator, distortion: float = 1.0) -> np.ndarray:
    """(L, 16, 8) uint8 0/1 letters of ``word`` (lowercase a-z) in one random writer's hand."""
    writer = Writer.draw(rng)
    return np.stack([normalise(letter_canvas(c, writer, rng, distortion)) for c in word])


def word_picture(word: str, rng: np.random.Generator, distortion: float = 1.0, gap: int = 6) -> np.ndarray:
    """(H, W) uint8 picture of a written word, dark ink on white (as a scan): its letters' canvases, each
    cropped to its ink columns, side by side with ``gap`` white columns between them (so the rule of
    :func:`segment_word` cuts it back into its letters)."""
    writer = Writer.draw(rng)
    parts = []
    for c in word:
        canvas = letter_canvas(c, writer, rng, distortion)
        on = np.nonzero((canvas > 77).any(0))[0]
        parts.append(canvas[:, on.min() : on.max() + 1] if on.size else canvas[:, :4])
        parts.append(np.zeros((CANVAS, gap), np.uint8))
    return 255 - np.concatenate(parts[:-1], axis=1)


def segment_word(gray: np.ndarray) -> np.ndarray:
    """(L, 16, 8) uint8 0/1 letters of a word picture, by the documented rule (docs/ocr.md):

    - a strip 16 pixels high whose width is a multiple of 8 and whose pixels take at most two values is read
      as 16 x 8 letters side by side (Taskar's letters; ink is the rarer value);
    - otherwise the picture is binarised (Otsu's threshold; ink is the rarer side), and every maximal run of
      columns holding ink is one letter (at least one empty column between letters), normalised as a
      generated letter (:func:`normalise`).

    Raises:
        ValueError: the picture is not 2-D or holds no ink.
    """
    gray = np.asarray(gray)
    if gray.ndim != 2 or gray.size == 0:
        raise ValueError(f"a word picture must be a grey (H, W) image, got shape {gray.shape}")
    values = np.unique(gray)
    if values.size == 1:
        raise ValueError("the word picture holds no ink: every pixel has one value")
    if gray.shape[0] == HEIGHT and gray.shape[1] % WIDTH == 0 and values.size <= 2:
        ink = gray == values[-1] if (gray == values[-1]).mean() <= 0.5 else gray == values[0]
        return ink.reshape(HEIGHT, -1, WIDTH).transpose(1, 0, 2).astype(np.uint8)
    g8 = cv2.normalize(gray.astype(np.float32), None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    _, bw = cv2.threshold(g8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    ink = bw > 0
    if ink.mean() > 0.5:
        ink = ~ink
    cols = ink.any(0)
    if not cols.any():
        raise ValueError("the word picture holds no ink")
    edges = np.diff(np.r_[0, cols.astype(np.int8), 0])
    starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return np.stack([normalise(ink[:, a:b].astype(np.float32)) for a, b in zip(starts, stops, strict=True)])
