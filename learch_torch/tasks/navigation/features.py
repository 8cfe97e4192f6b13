"""Features of overhead images, computed from the image alone.

Per cell: RGB and HSV channels (hue as cos/sin weighted by saturation), Gaussian smoothings of R, G, B, S, V at
each sigma (default 1, 3, 5, 7, 9), gradient magnitude at two scales, a local-texture response, and a constant.

Large images are featurised in tiles (:func:`feature_tiles`): each tile is computed from a crop with a halo as
wide as the largest filter reaches, so its features equal those of the whole image (the tests check this to
1e-6; on x86 with the halo a multiple of 16 columns they are bit for bit equal).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import cv2
import numpy as np
import torch

DEFAULT_SIGMAS = (1.0, 3.0, 5.0, 7.0, 9.0)


def feature_names(sigmas: Sequence[float] = DEFAULT_SIGMAS) -> list[str]:
    base = ["r", "g", "b", "hue_cos", "hue_sin", "s", "v"]
    smooth = [f"{c}_blur{s:g}" for s in sigmas for c in ("r", "g", "b", "s", "v")]
    return base + smooth + ["grad1", "grad3", "texture", "const"]


def check_sigmas(sigmas: object, key: str = "task.sigmas") -> tuple[float, ...]:
    """``sigmas`` as a non-empty tuple of finite positive floats, or a ValueError naming ``key``."""
    if isinstance(sigmas, (int, float)) and not isinstance(sigmas, bool):
        sigmas = [sigmas]
    if not isinstance(sigmas, Sequence) or isinstance(sigmas, str) or not sigmas:
        raise ValueError(f"{key} must be a non-empty list of positive numbers (cells), got {sigmas!r}")
    out = []
    for s in sigmas:
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not np.isfinite(s) or s <= 0 or s > 1000:
            raise ValueError(
                f"{key} must hold positive numbers of at most 1000 cells, got {s!r} in {list(sigmas)}"
            )
        out.append(float(s))
    return tuple(out)


def _gauss_radius(sigma: float) -> int:
    """Half-width of OpenCV's Gaussian kernel for float images (ksize = round(8 sigma + 1) | 1)."""
    return (int(round(sigma * 8 + 1)) | 1) // 2


def feature_halo(sigmas: Sequence[float] = DEFAULT_SIGMAS) -> int:
    """Cells around a tile that :func:`image_features` reads: the widest Gaussian, the gradient (Sobel 3x3 then
    a sigma-3 blur) and the 5x5 texture window, rounded up to a multiple of 16 (SIMD lanes line up)."""
    reach = max(max(_gauss_radius(s) for s in sigmas), 1 + _gauss_radius(3.0), 2) + 1
    return -(-reach // 16) * 16


def feature_tiles(
    image: np.ndarray, sigmas: Sequence[float] = DEFAULT_SIGMAS, tile: int = 256
) -> Iterator[tuple[slice, slice, np.ndarray]]:
    """Features of an image tile by tile: yields (rows, cols, (h, w, d) float32 features of image[rows, cols]).

    Memory is bounded by one tile plus its halo: about (tile + 2 halo)^2 * d * 4 bytes of features (and a few
    times that in OpenCV temporaries), whatever the image size.
    """
    if tile < 16 or tile % 16:
        raise ValueError(f"tile must be a positive multiple of 16 cells, got {tile!r}")
    h, w = image.shape[:2]
    halo = feature_halo(sigmas)
    for r0 in range(0, h, tile):
        r1 = min(h, r0 + tile)
        a, b = max(0, r0 - halo), min(h, r1 + halo)
        for c0 in range(0, w, tile):
            c1 = min(w, c0 + tile)
            c, d = max(0, c0 - halo), min(w, c1 + halo)
            f = image_features(image[a:b, c:d], sigmas)
            yield slice(r0, r1), slice(c0, c1), f[r0 - a : r1 - a, c0 - c : c1 - c]


def image_features(image: np.ndarray, sigmas: Sequence[float] = DEFAULT_SIGMAS) -> np.ndarray:
    """(H, W, d) float32 features of an (H, W, 3) uint8 RGB image; d = len(feature_names(sigmas))."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be (H, W, 3) uint8 RGB, got shape {image.shape} dtype {image.dtype}")
    rgb = image.astype(np.float32) / 255.0
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV_FULL).astype(np.float32) / 255.0
    hue = 2 * np.pi * hsv[..., 0]
    s, v = hsv[..., 1], hsv[..., 2]
    chans = [rgb[..., 0], rgb[..., 1], rgb[..., 2], s * np.cos(hue), s * np.sin(hue), s, v]
    blur_src = np.stack([rgb[..., 0], rgb[..., 1], rgb[..., 2], s, v], axis=-1)
    for sigma in sigmas:
        b = cv2.GaussianBlur(blur_src, (0, 0), float(sigma), borderType=cv2.BORDER_REFLECT)
        chans.extend(b[..., i] for i in range(5))
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    grad = np.sqrt(gx**2 + gy**2)
    chans.append(cv2.GaussianBlur(grad, (0, 0), 1.0))
    chans.append(cv2.GaussianBlur(grad, (0, 0), 3.0))
    mean = cv2.blur(gray, (5, 5))
    chans.append(np.sqrt(np.maximum(cv2.blur(gray * gray, (5, 5)) - mean * mean, 0.0)))
    chans.append(np.ones_like(gray))
    return np.stack(chans, axis=-1).astype(np.float32)


FEATURE_KINDS = ("engineered", "pixels")


def pixel_tensor(image: np.ndarray, device: str | torch.device = "cpu") -> torch.Tensor:
    """(H*W, 3) float32 raw bands of an (H, W, 3) uint8 image in [0, 1], rows in row-major cell order (the
    features of ``task.features=pixels``, which a convolutional regressor reads as a (3, H, W) map)."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be (H, W, 3) uint8 RGB, got shape {image.shape} dtype {image.dtype}")
    return torch.from_numpy(image.reshape(-1, 3).astype(np.float32) / 255.0).to(device)


def feature_tensor(
    image: np.ndarray, sigmas: Sequence[float] = DEFAULT_SIGMAS, device: str | torch.device = "cpu"
) -> torch.Tensor:
    """(H*W, d) float32 tensor of :func:`image_features`, rows in row-major cell order."""
    f = image_features(image, sigmas)
    return torch.from_numpy(f.reshape(-1, f.shape[-1])).to(device)
