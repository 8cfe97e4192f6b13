"""Counter-based normal noise: one reproducible stream per problem, whatever the batch it is drawn in.

A problem's noise depends only on its seed, the draw index and the element index (a 32-bit integer hash,
"lowbias32", then Box-Muller), so a batch of problems draws exactly the numbers each problem would draw alone,
on any device. Integer arithmetic stays below 2^63 (products split into 16-bit halves).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__ = ["counter_normal", "counter_uniform"]

_MASK = 0xFFFFFFFF


def _mul32(x: Tensor, c: int) -> Tensor:
    lo, hi = c & 0xFFFF, c >> 16
    return (x * lo + (((x * hi) & 0xFFFF) << 16)) & _MASK


def _hash32(x: Tensor) -> Tensor:
    x = x & _MASK
    x = x ^ (x >> 16)
    x = _mul32(x, 0x7FEB352D)
    x = x ^ (x >> 15)
    x = _mul32(x, 0x846CA68B)
    return x ^ (x >> 16)


def counter_normal(seeds: Tensor, draw: int | Tensor, shape: tuple[int, ...], dtype: torch.dtype) -> Tensor:
    """Standard normal noise ``(B, *shape)`` for problems with the given seeds at a draw index.

    Args:
        seeds: ``(B,)`` integer seeds (any values; taken modulo 2^32).
        draw: draw index, an int or a ``(B,)`` integer tensor.
        shape: shape of each problem's sample.
        dtype: floating dtype of the result (device follows ``seeds``).

    Returns:
        ``(B, *shape)`` tensor.
    """
    if seeds.ndim != 1 or seeds.is_floating_point():
        raise ValueError(
            f"seeds must be a 1-D integer tensor, got {seeds.dtype} of shape {tuple(seeds.shape)}"
        )
    dev = seeds.device
    draw = torch.as_tensor(draw, dtype=torch.int64, device=dev).expand(seeds.shape[0])
    key = _hash32(_hash32(seeds.to(torch.int64)) + _hash32(draw * 2 + 1))
    count = math.prod(shape)
    idx = torch.arange(count, dtype=torch.int64, device=dev)
    k = key.view(-1, 1)
    h1 = _hash32(k ^ _hash32(2 * idx))
    h2 = _hash32(k ^ _hash32(2 * idx + 1))
    u1 = (h1.double() + 0.5) / 4294967296.0
    u2 = (h2.double() + 0.5) / 4294967296.0
    z = torch.sqrt(-2.0 * torch.log(u1)) * torch.cos(2.0 * math.pi * u2)
    return z.to(dtype).reshape(seeds.shape[0], *shape)


def counter_uniform(seeds: Tensor, draw: int | Tensor, shape: tuple[int, ...], dtype: torch.dtype) -> Tensor:
    """Uniform noise in (0, 1), ``(B, *shape)``, from the same per-problem counter hash as :func:`counter_normal`.

    Args:
        seeds: ``(B,)`` integer seeds.
        draw: draw index, an int or a ``(B,)`` integer tensor.
        shape: shape of each problem's sample.
        dtype: floating dtype of the result (device follows ``seeds``).

    Returns:
        ``(B, *shape)`` tensor with values in (0, 1).
    """
    if seeds.ndim != 1 or seeds.is_floating_point():
        raise ValueError(
            f"seeds must be a 1-D integer tensor, got {seeds.dtype} of shape {tuple(seeds.shape)}"
        )
    dev = seeds.device
    draw = torch.as_tensor(draw, dtype=torch.int64, device=dev).expand(seeds.shape[0])
    key = _hash32(_hash32(seeds.to(torch.int64) + 0x5BD1E995) + _hash32(draw * 2))
    idx = torch.arange(math.prod(shape), dtype=torch.int64, device=dev)
    h = _hash32(key.view(-1, 1) ^ _hash32(idx))
    return ((h.double() + 0.5) / 4294967296.0).to(dtype).reshape(seeds.shape[0], *shape)
