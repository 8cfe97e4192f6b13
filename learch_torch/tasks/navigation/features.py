"""Features of overhead images, computed from the image alone.

Per cell: RGB and HSV channels (hue as cos/sin weighted by saturation), Gaussian smoothings of R, G, B, S, V at
each sigma (default 1, 3, 5, 7, 9), gradient magnitude at two scales, a local-texture response, and a constant.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
import torch

DEFAULT_SIGMAS = (1.0, 3.0, 5.0, 7.0, 9.0)


def feature_names(sigmas: Sequence[float] = DEFAULT_SIGMAS) -> list[str]:
    base = ["r", "g", "b", "hue_cos", "hue_sin", "s", "v"]
    smooth = [f"{c}_blur{s:g}" for s in sigmas for c in ("r", "g", "b", "s", "v")]
    return base + smooth + ["grad1", "grad3", "texture", "const"]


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


def feature_tensor(
    image: np.ndarray, sigmas: Sequence[float] = DEFAULT_SIGMAS, device: str | torch.device = "cpu"
) -> torch.Tensor:
    """(H*W, d) float32 tensor of :func:`image_features`, rows in row-major cell order."""
    f = image_features(image, sigmas)
    return torch.from_numpy(f.reshape(-1, f.shape[-1])).to(device)
