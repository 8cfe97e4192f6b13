"""Convolutional cost terms: a small fully-convolutional ensemble from image bands to the per-cell log-cost.

Deep functional gradients (exponentiated LEARCH, Algorithm 11, whose regressor sees pixels): each iteration fits
a :class:`ConvEnsemble` h_t to the impulses of Eq. 6.2 by weighted least squares, exactly as the MLP ensembles
are fitted, except that an impulse carries the r x r patch of standardised bands around its cell instead of
the cell's feature row. Every convolution is *valid* (no padding inside the network): a net of receptive field
r maps an (n, C, r, r) patch to one value, and a (C, H + r - 1, W + r - 1) map to (H, W) values. The map is
padded once, by r // 2 cells of border replication (:func:`pad_grid`), and patches are cut from that same padded
map (:func:`grid_patches`), so the value fitted on a patch is the value of the full-map network at its centre,
borders included. Full maps are evaluated in overlapping tiles (:meth:`ConvEnsemble.evaluate_map`): memory is
bounded by one tile's activations whatever the map size.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import torch
import torch.nn.functional as F  # noqa: N812
from torch import nn

if TYPE_CHECKING:
    from learch_torch.core.impulses import ImpulseSet

_ACTIVATIONS = {"tanh": torch.tanh, "relu": torch.relu, "sigmoid": torch.sigmoid}
EVAL_CHUNK = 8192
"""Patches per forward when a fit's loss is evaluated over all impulses (bounded memory)."""


def kernel_sizes(receptive_field: int, depth: int) -> list[int]:
    """Kernel sizes of the ``depth`` layers of a net of receptive field r: ``[r - 2 (depth - 2), 3, ..., 3, 1]``
    (one r x r layer when depth is 1), so that ``sum(k - 1) + 1 == r``.

    Raises:
        ValueError: r not odd and >= 1, depth < 1, or r too small for the depth (r >= 2 depth - 3).
    """
    r, d = receptive_field, depth
    if isinstance(r, bool) or not isinstance(r, int) or r < 1 or r % 2 == 0:
        raise ValueError(f"regressor.receptive_field must be an odd integer >= 1 (cells), got {r!r}")
    if isinstance(d, bool) or not isinstance(d, int) or d < 1:
        raise ValueError(f"regressor.depth must be an integer >= 1 (conv layers), got {d!r}")
    if d == 1:
        return [r]
    first = r - 2 * (d - 2)
    if first < 1:
        raise ValueError(
            f"regressor.receptive_field={r} is too small for regressor.depth={d}: a net of depth d has "
            f"receptive field at least 2 d - 3 = {2 * d - 3}; raise the one or lower the other"
        )
    return [first] + [3] * (d - 2) + [1]


def pad_grid(x: torch.Tensor, receptive_field: int) -> torch.Tensor:
    """Border replication by r // 2 cells: (C, H, W) -> (C, H + r - 1, W + r - 1), the padding both the full-map
    evaluation and the impulse patches use."""
    p = receptive_field // 2
    return F.pad(x.unsqueeze(0), (p, p, p, p), mode="replicate")[0] if p else x


def grid_patches(padded: torch.Tensor, width: int, elements: torch.Tensor, size: int) -> torch.Tensor:
    """The size x size patches of a :func:`pad_grid` map centred at cells ``elements``.

    Args:
        padded: (C, H + size - 1, W + size - 1) padded map.
        width: W, the map's width (cells are row-major indices ``row * W + col``).
        elements: (n,) int64 cell indices.
        size: r, the patch side (odd).

    Returns:
        (n, C, size, size) patches; patch i equals ``padded[:, row_i : row_i + size, col_i : col_i + size]``.
    """
    rows, cols = elements // width, elements % width
    offs = torch.arange(size, device=padded.device)
    rr = (rows[:, None] + offs)[:, :, None]  # (n, size, 1)
    cc = (cols[:, None] + offs)[:, None, :]  # (n, 1, size)
    return padded[:, rr, cc].permute(1, 0, 2, 3)  # (C, n, size, size) -> (n, C, size, size)


@functools.lru_cache(maxsize=64)
def toeplitz_index(c_in: int, c_out: int, kernel: int, side: int) -> torch.Tensor:
    """Where the valid convolution of (c_in, side, side) inputs by (c_out, c_in, kernel, kernel) weights puts each
    weight in its (c_in side^2, c_out side'^2) matrix (side' = side - kernel + 1): (d_in, d_out) int64 indices into
    the flattened weights, ``c_out c_in kernel^2`` (one past the last weight) where the matrix is 0."""
    out = side - kernel + 1
    ci, y, x = (
        a.reshape(-1, 1) for a in torch.meshgrid(*map(torch.arange, (c_in, side, side)), indexing="ij")
    )
    co, oy, ox = (
        a.reshape(1, -1) for a in torch.meshgrid(*map(torch.arange, (c_out, out, out)), indexing="ij")
    )
    dy, dx = y - oy, x - ox  # (d_in, d_out) kernel offsets
    inside = (dy >= 0) & (dy < kernel) & (dx >= 0) & (dx < kernel)
    flat = ((co * c_in + ci) * kernel + dy) * kernel + dx
    return torch.where(inside, flat, torch.full_like(flat, c_out * c_in * kernel * kernel))


def block_map(block: torch.Tensor, shape: Sequence[int]) -> torch.Tensor:
    """An (H*W, C) feature block (row-major cells) as a (C, H, W) map."""
    h, w = int(shape[0]), int(shape[1])
    if block.shape[0] != h * w:
        raise ValueError(f"a block of {block.shape[0]} rows is not a {h}x{w} grid")
    return block.T.reshape(block.shape[1], h, w)


class ConvEnsemble(nn.Module):
    """Mean of k fully-convolutional nets of valid convolutions, all members in one grouped convolution per layer.

    Layer kernels are :func:`kernel_sizes` (receptive field r); every layer but the last is followed by the
    activation; the last is 1 x 1 to one output per member. Patches: (N, C, r, r) -> (N,); maps:
    :meth:`evaluate_map` (C, H, W) -> (H*W,), in tiles of ``tile`` cells a side.

    Args:
        in_dim: input bands C.
        members: ensemble size k.
        width: channels of every hidden layer of each member.
        depth: conv layers.
        receptive_field: r (odd).
        activation: ``tanh``, ``relu`` or ``sigmoid``.
        tile: output cells a side of one tile of :meth:`evaluate_map`.
    """

    def __init__(
        self,
        in_dim: int,
        members: int = 4,
        width: int = 8,
        depth: int = 3,
        receptive_field: int = 7,
        activation: str = "tanh",
        tile: int = 256,
    ) -> None:
        super().__init__()
        if activation not in _ACTIVATIONS:
            raise ValueError(
                f"regressor.activation must be one of {sorted(_ACTIVATIONS)}, got {activation!r}"
            )
        for key, v in (("in_dim", in_dim), ("members", members), ("width", width), ("tile", tile)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"regressor.{key} must be a positive integer, got {v!r}")
        self.kernels = kernel_sizes(receptive_field, depth)
        self.in_dim, self.members, self.width, self.depth = in_dim, members, width, depth
        self.receptive_field, self.activation, self.tile = receptive_field, activation, tile
        ins = [in_dim] + [width] * (depth - 1)
        outs = [width] * (depth - 1) + [1]
        self.weights = nn.ParameterList(
            [
                nn.Parameter(torch.zeros(members * o, i, k, k))
                for i, o, k in zip(ins, outs, self.kernels, strict=True)
            ]
        )
        self.biases = nn.ParameterList([nn.Parameter(torch.zeros(members * o)) for o in outs])

    def init_args(self) -> dict[str, Any]:
        return {
            "in_dim": self.in_dim,
            "members": self.members,
            "width": self.width,
            "depth": self.depth,
            "receptive_field": self.receptive_field,
            "activation": self.activation,
            "tile": self.tile,
        }

    def reset(self, generator: torch.Generator) -> None:
        """Random initialisation from ``generator``: weights N(0, 1 / fan_in), hidden biases N(0, 0.01)."""
        with torch.no_grad():
            for n, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
                fan_in = w.shape[1] * w.shape[2] * w.shape[3]
                w.copy_(torch.randn(w.shape, generator=generator).to(w) / math.sqrt(fan_in))
                last = n == len(self.weights) - 1
                b.copy_(torch.zeros(b.shape) if last else 0.1 * torch.randn(b.shape, generator=generator))

    def _map_net(self, x: torch.Tensor) -> torch.Tensor:
        """Every layer as a convolution on (B, C, S, S) maps -> (B, k, S - r + 1, S - r + 1) member outputs (the
        first layer shared by the members, the others grouped by member)."""
        act = _ACTIVATIONS[self.activation]
        for n, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = F.conv2d(x, w, b, groups=self.members if n > 0 else 1)
            if n < len(self.weights) - 1:
                x = act(x)
        return x

    def _layer_matrix(self, n: int, side: int) -> tuple[torch.Tensor, torch.Tensor, int]:
        """Layer n on (c_in, side, side) inputs as per-member matrices: (k, c_in side^2, c_out side'^2) (the
        convolution's Toeplitz matrix, gathered from the weights), its (k, 1, c_out side'^2) bias and side'."""
        w, b, k = self.weights[n], self.biases[n], self.members
        c_out, c_in, kk = w.shape[0] // k, w.shape[1], w.shape[2]
        out = side - kk + 1
        idx = toeplitz_index(c_in, c_out, kk, side).to(w.device)
        flat = torch.cat([w.reshape(k, -1), w.new_zeros(k, 1)], dim=1)  # the last slot: the matrix's zeros
        bias = b.reshape(k, c_out, 1).expand(k, c_out, out * out).reshape(k, 1, c_out * out * out)
        mat = flat.gather(1, idx.reshape(1, -1).expand(k, -1)).reshape(k, *idx.shape)  # backward: scatter_add
        return mat, bias, out

    def _patch_net(self, x: torch.Tensor) -> torch.Tensor:
        """Every layer on flattened r x r patches, (k or 1, n, C r^2) -> (k, n): a batched matmul a layer, which
        on the CPU is many times faster than grouped convolutions of such small inputs (and equal to them)."""
        act, side = _ACTIVATIONS[self.activation], self.receptive_field
        for n in range(len(self.weights)):
            mat, bias, side = self._layer_matrix(n, side)
            x = torch.baddbmm(bias, x.expand(self.members, *x.shape[1:]), mat)
            if n < len(self.weights) - 1:
                x = act(x)
        return x.squeeze(-1)

    def members_forward(self, x: torch.Tensor) -> torch.Tensor:
        """Per-member outputs for per-member patches: (k, n, C, r, r) -> (k, n)."""
        return self._patch_net(x.reshape(x.shape[0], x.shape[1], -1).to(self.weights[0].dtype))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Ensemble mean h on patches: (N, C, r, r) -> (N,)."""
        if x.ndim != 4 or x.shape[1] != self.in_dim or x.shape[2:] != (self.receptive_field,) * 2:
            raise ValueError(
                f"a convolutional term takes (N, {self.in_dim}, {self.receptive_field}, {self.receptive_field}) "
                f"patches, got shape {tuple(x.shape)}; evaluate maps with evaluate_map"
            )
        return self._patch_net(x.reshape(1, x.shape[0], -1).to(self.weights[0].dtype)).mean(dim=0)

    def evaluate_map(self, x: torch.Tensor) -> torch.Tensor:
        """The ensemble mean at every cell of a (C, H, W) map, border-replicated as :func:`pad_grid`: (H*W,).

        Tiles of ``tile`` x ``tile`` output cells are evaluated one at a time, each from its crop of the padded
        map (the tile plus r - 1 cells of overlap), so memory beyond the map is one tile's activations, about
        ``members * width * (tile + r - 1)^2 * 4`` bytes per layer (8 MB for 4 x 8 channels at 256); the values
        equal an untiled evaluation.
        """
        c, h, w = x.shape
        if c != self.in_dim:
            raise ValueError(f"a convolutional term on {self.in_dim} bands got a map of {c} bands")
        r, t = self.receptive_field, self.tile
        xp = pad_grid(x.to(self.weights[0].dtype), r).unsqueeze(0)  # (1, C, H + r - 1, W + r - 1)
        out = torch.empty(h, w, dtype=xp.dtype, device=xp.device)
        for r0 in range(0, h, t):
            r1 = min(h, r0 + t)
            for c0 in range(0, w, t):
                c1 = min(w, c0 + t)
                crop = xp[:, :, r0 : r1 + r - 1, c0 : c1 + r - 1]
                out[r0:r1, c0:c1] = self._map_net(crop)[0].mean(dim=0)
        return out.reshape(-1)


def is_grid_function(fn: object) -> bool:
    """Whether ``fn`` needs the grid shape of the rows it scores (a convolutional term)."""
    return isinstance(fn, ConvEnsemble)


def check_fit_settings(settings: Any, integers: Sequence[str]) -> None:
    """One-line ``ValueError`` unless each of ``integers`` is a positive integer and ``lr`` is > 0 (the
    ``regressor.*`` keys of an ensemble fitted by gradient steps)."""
    for name in integers:
        value = getattr(settings, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"regressor.{name} must be a positive integer, got {value!r}")
    if not settings.lr > 0:
        raise ValueError(f"regressor.lr must be > 0, got {settings.lr!r}")


@dataclass
class CNNRegressor:
    """Fits a :class:`ConvEnsemble` to impulse patches by weighted least squares (4.1.1), all members batched.

    As :class:`~learch_torch.core.regressors.MLPEnsembleRegressor`: each member sees its own weighted bootstrap of
    the impulses (drawn with probability proportional to |g|) and takes ``steps`` full-batch Adam steps on its
    unit-weight squared loss. The fit runs on the impulses' device (the features' device). The learner reads
    ``receptive_field`` and hands in (N, C, r, r) patches of the standardised bands (:func:`grid_patches`).

    Args:
        members: ensemble size k.
        width: hidden channels per member.
        depth: conv layers.
        receptive_field: r, cells a side that one cost sees (odd).
        activation: hidden non-linearity.
        steps: full-batch Adam steps per fit.
        lr: Adam learning rate.
        max_samples: bootstrap sample size per member.
        weight_decay: L2 on the weights.
        tile: output cells a side of one tile when whole maps are evaluated (memory, not values).
    """

    members: int = 4
    width: int = 8
    depth: int = 3
    receptive_field: int = 7
    activation: str = "tanh"
    steps: int = 100
    lr: float = 0.01
    max_samples: int = 2048
    weight_decay: float = 0.0
    tile: int = 256

    def __post_init__(self) -> None:
        check_fit_settings(self, ("members", "width", "steps", "max_samples", "tile"))
        if self.activation not in _ACTIVATIONS:
            raise ValueError(
                f"regressor.activation must be one of {sorted(_ACTIVATIONS)}, got {self.activation!r}"
            )
        kernel_sizes(self.receptive_field, self.depth)  # validates both

    def _ensemble(self, dim: int) -> ConvEnsemble:
        return ConvEnsemble(
            dim, self.members, self.width, self.depth, self.receptive_field, self.activation, self.tile
        )

    def zero(self, dim: int) -> ConvEnsemble:
        """An all-zero ensemble on ``dim`` bands (its output is 0 everywhere)."""
        return self._ensemble(dim)

    def fit(self, data: ImpulseSet, generator: torch.Generator) -> tuple[ConvEnsemble, float]:
        """Fit to impulse patches ``data.features`` (N, C, r, r); returns the ensemble and its weighted
        training loss over all N impulses. Randomness only from ``generator``."""
        x = data.features
        r = self.receptive_field
        if x.ndim != 4 or x.shape[2:] != (r, r):
            raise ValueError(
                f"regressor=cnn fits (N, C, {r}, {r}) impulse patches, got features of shape {tuple(x.shape)}: "
                "use it with a functional-gradient learner (learner=exp_learch or additive)"
            )
        n, dev = x.shape[0], x.device
        model = self._ensemble(int(x.shape[1])).to(dev)
        model.reset(generator)
        x, y = x.float(), data.targets.to(dev, torch.float32)
        p = data.weights.detach().to("cpu", torch.float64)
        m = min(self.max_samples, n)
        draws = torch.multinomial(
            (p / p.sum()).expand(self.members, n), m, replacement=True, generator=generator
        )
        draws = draws.to(dev)
        xb, yb = x[draws], y[draws]  # (k, m, C, r, r), (k, m)
        opt = torch.optim.Adam(model.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        for _ in range(self.steps):
            opt.zero_grad(set_to_none=True)
            loss = ((model.members_forward(xb) - yb) ** 2).mean(dim=1).sum()
            loss.backward()
            opt.step()
        model.requires_grad_(False)
        with torch.no_grad():
            pred = torch.cat([model(x[i : i + EVAL_CHUNK]) for i in range(0, n, EVAL_CHUNK)])
            wts = data.weights.to(dev, torch.float32)
            fit_loss = float((wts * (pred - y) ** 2).sum() / wts.sum())
        return model, fit_loss
