"""Per-point LADAR features and the k-nearest-neighbour AMN graph of a point cloud (thesis 7.4.2).

Per point: the height above the ground (the ground is the lowest point of 2 m grid cells, smoothed by a 3 x 3
minimum), local PCA shape of its k nearest neighbours (linearity (l1 - l2) / l1, planarity (l2 - l3) / l1,
scatter l3 / l1, the verticality of the normal and of the principal direction), and a spin image (Johnson &
Hebert 1999): the histogram of the neighbours' radial distance alpha from the normal line and signed height beta
along the normal. Features are whitened with the training split's mean and covariance (:class:`Whitener`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree


def height_above_ground(points: np.ndarray, cell: float = 2.0) -> np.ndarray:
    """(n,) z minus the ground height, the ground being the smoothed per-cell minimum z of (n, 3) points."""
    ij = np.floor((points[:, :2] - points[:, :2].min(0)) / cell).astype(np.int64)
    shape = tuple(ij.max(0) + 1)
    low = np.full(shape, np.inf)
    np.minimum.at(low, (ij[:, 0], ij[:, 1]), points[:, 2])
    low = ndimage.minimum_filter(low, size=3, mode="nearest")
    return points[:, 2] - low[ij[:, 0], ij[:, 1]]


def shape_features(points: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """(n, 5) local PCA shape of (n, k) neighbour indices: linearity, planarity, scatter, |normal_z|,
    |principal_z|."""
    q = points[neighbours]  # (n, k, 3)
    q = q - q.mean(1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", q, q) / neighbours.shape[1]
    val, vec = np.linalg.eigh(cov)  # ascending
    l3, l2, l1 = (np.maximum(val[:, i], 0.0) for i in range(3))
    l1 = np.maximum(l1, 1e-12)
    return np.stack([(l1 - l2) / l1, (l2 - l3) / l1, l3 / l1, np.abs(vec[:, 2, 0]), np.abs(vec[:, 2, 2])], 1)


def spin_images(
    points: np.ndarray, neighbours: np.ndarray, radius: float = 1.5, bins: tuple[int, int] = (3, 4)
) -> np.ndarray:
    """(n, A * B) spin-image histograms: neighbours binned by alpha in [0, radius) (A bins) and beta in
    [-radius, radius) (B bins) about each point's PCA normal, divided by the neighbour count."""
    n, k = neighbours.shape
    q = points[neighbours] - points[:, None]  # (n, k, 3)
    c = q - q.mean(1, keepdims=True)
    _, vec = np.linalg.eigh(np.einsum("nki,nkj->nij", c, c))
    normal = vec[:, :, 0]
    normal = normal * np.where(normal[:, 2:3] < 0, -1.0, 1.0)  # point the normal up
    beta = np.einsum("nki,ni->nk", q, normal)
    alpha = np.sqrt(np.maximum((q**2).sum(2) - beta**2, 0.0))
    a_bin = np.floor(alpha / radius * bins[0]).astype(np.int64)
    b_bin = np.floor((beta + radius) / (2 * radius) * bins[1]).astype(np.int64)
    ok = (a_bin < bins[0]) & (b_bin >= 0) & (b_bin < bins[1])
    flat = np.repeat(np.arange(n), k)[ok.ravel()] * (bins[0] * bins[1]) + (a_bin * bins[1] + b_bin)[ok]
    hist = np.bincount(flat, minlength=n * bins[0] * bins[1]).reshape(n, -1)
    return hist / k


def point_features(points: np.ndarray, k: int = 16, spin_k: int = 32) -> np.ndarray:
    """(n, 18) raw features: height above ground, 5 PCA shape features, 12 spin-image bins."""
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < max(k, spin_k):
        raise ValueError(
            f"a point cloud must be an (n, 3) array of n >= {max(k, spin_k)} points, got shape {points.shape}"
        )
    tree = cKDTree(points)
    _, nb = tree.query(points, max(k, spin_k))
    h = height_above_ground(points)
    return np.column_stack([h, shape_features(points, nb[:, :k]), spin_images(points, nb[:, :spin_k])])


def knn_edges(points: np.ndarray, k: int) -> np.ndarray:
    """(m, 2) int64 undirected edges joining every point to its k nearest neighbours (each pair once)."""
    _, nb = cKDTree(points).query(points, k + 1)
    i = np.repeat(np.arange(len(points)), k)
    j = nb[:, 1:].ravel()
    pairs = np.stack([np.minimum(i, j), np.maximum(i, j)], 1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    return np.unique(pairs, axis=0)


@dataclass(frozen=True)
class Whitener:
    """x -> (x - mean) @ transform, transform = U diag(1 / sqrt(s + eps)) U^T (ZCA) of the training covariance
    U diag(s) U^T: decorrelated features of unit variance (7.4.2)."""

    mean: np.ndarray
    transform: np.ndarray

    @classmethod
    def fit(cls, x: np.ndarray, eps: float = 1e-6) -> Whitener:
        """The whitener of (n, d) training features."""
        mean = x.mean(0)
        s, u = np.linalg.eigh(np.cov(x - mean, rowvar=False))
        return cls(mean, (u / np.sqrt(np.maximum(s, 0.0) + eps)) @ u.T)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mean) @ self.transform
