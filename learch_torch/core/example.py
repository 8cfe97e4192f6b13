"""The one interface every learner sees: an :class:`Example`, grouped into an :class:`ExampleSet`.

An example is a set of M *elements* (grid cells, candidate footholds, grasp cells, body points) with a feature
matrix over them, a planner from positive per-element costs to an optimal visitation, the demonstrated
visitation and a loss field. Everything task-specific lives behind it (thesis 6.1-6.2).

Examples that share a world share a feature *block*: every demonstrated path on one overhead image sees the same
(H*W, d) features, and 10,000 footstep decisions of 961 candidates each can be one (10,000*961, d) block with
each decision a row range of it. An :class:`ExampleSet` owns the distinct blocks and, per example, its block and
row offset, so the cost function is evaluated once per block per iteration and every learner, cache and
standardiser works on blocks, never on tensor identities.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np
import torch

from learch_torch.planning.elements import ElementPlanner, Visitation


@dataclass(eq=False)
class Example:
    """One demonstration.

    Attributes:
        features: (M, d) float tensor F_i: the example's rows of its feature block (a view, not a copy).
        demo: demonstrated visitation mu_i (sparse over the M elements).
        loss: (M,) float64 loss field l_i >= 0 (0 on the demonstration).
        planner: turns (M,) positive costs into the optimal visitation.
        name: for logs.
        info: task-specific data (map shape, demonstrated path, hidden costs for metrics, ...).
        grid_shape: (H, W) when the M = H*W elements are the cells of an image grid in row-major order (the
            examples' features then form a (d, H, W) map, which convolutional cost terms need); None otherwise.
    """

    features: torch.Tensor
    demo: Visitation
    loss: np.ndarray
    planner: ElementPlanner
    name: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    grid_shape: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if self.features.ndim != 2:
            raise ValueError(
                f"example {self.name!r}: features must be (M, d), got shape {tuple(self.features.shape)}"
            )
        m = self.features.shape[0]
        if self.planner.num_elements != m:
            raise ValueError(
                f"example {self.name!r}: planner has {self.planner.num_elements} elements, features have {m}"
            )
        self.loss = np.ascontiguousarray(self.loss, dtype=np.float64)
        if self.loss.shape != (m,):
            raise ValueError(f"example {self.name!r}: loss must have shape ({m},), got {self.loss.shape}")
        if not np.all(np.isfinite(self.loss)) or np.any(self.loss < 0):
            raise ValueError(f"example {self.name!r}: loss field must be finite and >= 0")
        if len(self.demo.indices) == 0:
            raise ValueError(f"example {self.name!r}: the demonstration visits no element")
        if self.grid_shape is not None:
            h, w = (int(v) for v in self.grid_shape)
            if h < 1 or w < 1 or h * w != m:
                raise ValueError(
                    f"example {self.name!r}: grid shape {self.grid_shape} does not hold its {m} elements"
                )
            self.grid_shape = (h, w)
        if self.demo.indices.min() < 0 or self.demo.indices.max() >= m:
            raise ValueError(f"example {self.name!r}: demonstration indices outside [0, {m})")

    @property
    def num_elements(self) -> int:
        return int(self.features.shape[0])


class ExampleSet(Sequence[Example]):
    """Examples with their distinct feature blocks made explicit.

    Example i owns rows ``offsets[i] : offsets[i] + M_i`` of block ``block_of[i]``; its ``features`` are that
    row range (a view). Build one with :meth:`from_blocks` (explicit blocks and offsets) or :meth:`of` (examples
    whose ``features`` are the very same tensor share a block at offset 0).

    Args:
        blocks: the distinct (M_b, d) feature tensors, one dimension d and one device for all.
        examples: the examples, in order.
        block_of: (N,) block index of each example.
        offsets: (N,) first row of each example inside its block.
        shapes: per block its grid shape (H, W) (H*W rows in row-major cell order) or None; None: taken from
            an example that covers the whole block from row 0 with a ``grid_shape`` (:attr:`shapes`).
    """

    def __init__(
        self,
        blocks: Sequence[torch.Tensor],
        examples: Sequence[Example],
        block_of: Sequence[int],
        offsets: Sequence[int],
        shapes: Sequence[tuple[int, int] | None] | None = None,
    ) -> None:
        self.blocks = list(blocks)
        self._examples = list(examples)
        self.block_of = np.asarray(block_of, dtype=np.int64).reshape(-1)
        self.offsets = np.asarray(offsets, dtype=np.int64).reshape(-1)
        n = len(self._examples)
        if self.block_of.shape != (n,) or self.offsets.shape != (n,):
            raise ValueError(f"{n} examples need {n} block indices and offsets")
        if self.blocks:
            dims = {int(b.shape[1]) for b in self.blocks if b.ndim == 2}
            if any(b.ndim != 2 for b in self.blocks) or len(dims) != 1:
                raise ValueError("feature blocks must all be (M_b, d) with one feature dimension d")
            if len({b.device for b in self.blocks}) != 1:
                raise ValueError("feature blocks must all live on one device")
        for i, ex in enumerate(self._examples):
            b, off = int(self.block_of[i]), int(self.offsets[i])
            if not 0 <= b < len(self.blocks):
                raise ValueError(f"example {ex.name!r}: block {b} outside [0, {len(self.blocks)})")
            block = self.blocks[b]
            m = ex.num_elements
            if off < 0 or off + m > block.shape[0]:
                raise ValueError(
                    f"example {ex.name!r}: rows [{off}, {off + m}) outside its block of {block.shape[0]} rows"
                )
            if m and (
                ex.features.data_ptr() != block[off].data_ptr() or ex.features.stride() != block.stride()
            ):
                raise ValueError(
                    f"example {ex.name!r}: its features are not rows [{off}, {off + m}) of its block"
                )
        self.shapes = self._grid_shapes(shapes)

    def _grid_shapes(self, shapes: Sequence[tuple[int, int] | None] | None) -> list[tuple[int, int] | None]:
        """Per block (H, W) or None: ``shapes`` checked, or those of the examples covering whole blocks."""
        if shapes is None:
            found: list[tuple[int, int] | None] = [None] * len(self.blocks)
            for ex, b, off in zip(self._examples, self.block_of, self.offsets, strict=True):
                whole = off == 0 and ex.num_elements == self.blocks[int(b)].shape[0]
                if whole and ex.grid_shape is not None and found[int(b)] is None:
                    found[int(b)] = ex.grid_shape
            return found
        out = [None if s is None else (int(s[0]), int(s[1])) for s in shapes]
        if len(out) != len(self.blocks):
            raise ValueError(
                f"{len(self.blocks)} feature blocks need {len(self.blocks)} grid shapes, got {len(out)}"
            )
        for k, s in enumerate(out):
            if s is not None and s[0] * s[1] != self.blocks[k].shape[0]:
                raise ValueError(
                    f"block {k}: grid shape {s} does not hold its {self.blocks[k].shape[0]} rows"
                )
        return out

    # ------------------------------------------------------------------ construction
    @classmethod
    def of(cls, examples: Sequence[Example] | ExampleSet) -> ExampleSet:
        """Group examples whose ``features`` are one tensor object into one block (each at offset 0)."""
        if isinstance(examples, ExampleSet):
            return examples
        index: dict[int, int] = {}
        blocks: list[torch.Tensor] = []
        block_of = []
        for ex in examples:
            key = id(ex.features)
            if key not in index:
                index[key] = len(blocks)
                blocks.append(ex.features)
            block_of.append(index[key])
        return cls(blocks, examples, block_of, [0] * len(block_of))

    @classmethod
    def from_blocks(
        cls,
        blocks: Sequence[torch.Tensor],
        block_of: Sequence[int],
        offsets: Sequence[int],
        make: Callable[[int, torch.Tensor], Example],
        sizes: Sequence[int],
    ) -> ExampleSet:
        """Build examples on explicit blocks: ``make(i, features_i)`` returns example i given its row view.

        Args:
            blocks: (M_b, d) feature tensors.
            block_of, offsets, sizes: (N,) block, first row and number of elements of each example.
            make: builds example i from its (sizes[i], d) feature view.
        """
        examples = [
            make(i, blocks[int(b)][int(o) : int(o) + int(m)])
            for i, (b, o, m) in enumerate(zip(block_of, offsets, sizes, strict=True))
        ]
        return cls(blocks, examples, block_of, offsets)

    # ------------------------------------------------------------------ sequence protocol
    def __len__(self) -> int:
        return len(self._examples)

    @overload
    def __getitem__(self, i: int) -> Example: ...

    @overload
    def __getitem__(self, i: slice) -> list[Example]: ...

    def __getitem__(self, i: int | slice) -> Example | list[Example]:
        return self._examples[i]

    def __iter__(self) -> Iterator[Example]:
        return iter(self._examples)

    # ------------------------------------------------------------------ blocks
    @property
    def dim(self) -> int:
        """Feature dimension d."""
        return int(self.blocks[0].shape[1]) if self.blocks else 0

    @property
    def device(self) -> torch.device:
        """Where the features live (and so where the model lives)."""
        return self.blocks[0].device if self.blocks else torch.device("cpu")

    @property
    def num_rows(self) -> int:
        """Rows of all blocks together."""
        return int(sum(b.shape[0] for b in self.blocks))

    @property
    def block_rows(self) -> np.ndarray:
        """(B + 1,) first row of each block in the concatenation of all blocks (and the total)."""
        return np.concatenate([[0], np.cumsum([b.shape[0] for b in self.blocks])]).astype(np.int64)

    def rows(self, i: int, elements: np.ndarray) -> np.ndarray:
        """Global row indices (in the concatenation of all blocks) of example i's ``elements``."""
        return self.block_rows[self.block_of[i]] + self.offsets[i] + np.asarray(elements, dtype=np.int64)

    def split(self, block_values: Sequence[Any]) -> list[Any]:
        """Per example its slice ``[offset : offset + M_i]`` of its block's values (views, not copies)."""
        return [
            block_values[int(b)][int(o) : int(o) + ex.num_elements]
            for ex, b, o in zip(self._examples, self.block_of, self.offsets, strict=True)
        ]

    def costs(
        self,
        score_of: Callable[[int, torch.Tensor], torch.Tensor],
        link: Callable[[torch.Tensor], torch.Tensor],
    ) -> list[np.ndarray]:
        """Per example (M_i,) float64 costs ``link(score_of(b, block_b))``, each block evaluated once."""
        return self.split([link(score_of(b, blk)).cpu().numpy() for b, blk in enumerate(self.blocks)])

    def max_loss(self) -> list[np.ndarray]:
        """Per block (M_b,) the largest loss any of its examples puts on each row (0 where none)."""
        out = [np.zeros(b.shape[0]) for b in self.blocks]
        for ex, b, o in zip(self._examples, self.block_of, self.offsets, strict=True):
            seg = out[int(b)][int(o) : int(o) + ex.num_elements]
            np.maximum(seg, ex.loss, out=seg)
        return out


# ---------------------------------------------------------------------------------------------- shards
def assign_blocks(weights: Sequence[float] | np.ndarray, num_shards: int) -> np.ndarray:
    """Owner shard of each block: contiguous runs of blocks with about equal total weight.

    Block b goes to shard ``floor(num_shards * W_<b / W)`` (W_<b: the weight before it, W: the total):
    deterministic, contiguous in block order and balanced to within one block.

    Args:
        weights: (B,) non-negative work per block (:func:`block_work`).
        num_shards: number of shards (>= 1).

    Returns:
        (B,) int64 shard index of each block.
    """
    if num_shards < 1:
        raise ValueError(f"num_shards must be >= 1, got {num_shards}")
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) == 0:
        return np.zeros(0, np.int64)
    if w.sum() <= 0:
        w = np.ones_like(w)
    before = np.cumsum(w) - w
    return np.minimum((num_shards * before / w.sum()).astype(np.int64), num_shards - 1)


def block_work(rows: Sequence[int] | np.ndarray, problems: Sequence[int] | np.ndarray) -> np.ndarray:
    """(B,) work of each block per iteration: its rows times (1 + the planning problems on it)."""
    return np.asarray(rows, dtype=np.float64) * (1.0 + np.asarray(problems, dtype=np.float64))


@dataclass
class ExampleShard:
    """One shard of a split: whole feature blocks, and where they sit in the whole split.

    Attributes:
        examples: the shard's examples on its blocks.
        ids: (n,) indices of its examples in the whole split (ascending).
        blocks: (b,) indices of its blocks among the whole split's blocks (ascending).
        total_examples: examples of the whole split.
        total_blocks: blocks of the whole split.
    """

    examples: ExampleSet
    ids: np.ndarray
    blocks: np.ndarray
    total_examples: int
    total_blocks: int


def take_shard(examples: ExampleSet, shard: int, num_shards: int) -> ExampleShard:
    """Shard ``shard`` of ``num_shards`` of an example set, on whole blocks (:func:`assign_blocks` of
    :func:`block_work`): what a task's ``examples_shard`` must return for the same split."""
    if not 0 <= shard < num_shards:
        raise ValueError(f"shard index must be in [0, {num_shards}), got {shard}")
    counts = np.bincount(examples.block_of, minlength=len(examples.blocks))
    owner = assign_blocks(block_work([b.shape[0] for b in examples.blocks], counts), num_shards)
    blocks = np.flatnonzero(owner == shard).astype(np.int64)
    local = {int(b): k for k, b in enumerate(blocks)}
    ids = np.flatnonzero(np.isin(examples.block_of, blocks)).astype(np.int64)
    sub = ExampleSet(
        [examples.blocks[int(b)] for b in blocks],
        [examples[int(i)] for i in ids],
        [local[int(examples.block_of[i])] for i in ids],
        examples.offsets[ids].tolist(),
        [examples.shapes[int(b)] for b in blocks],
    )
    return ExampleShard(sub, ids, blocks, len(examples), len(examples.blocks))
