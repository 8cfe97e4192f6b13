"""Out-of-core example sets: feature blocks computed shard by shard, written to disk and memory-mapped.

``trainer.feature_cache=PATH`` (docs/scale.md): instead of holding every feature block of a split in memory,
``learch-train`` builds the split one shard at a time through the task's optional ``examples_shard`` hook
(:func:`~learch_torch.core.task.examples_shard`), writes each block's (M_b, d) features and its examples' loss
fields as ``.npy`` files under ``PATH/SPLIT/`` and replaces them by memory maps of those files. The trainer then
reads feature rows from the page cache or the disk when it evaluates a new term (once per block per iteration,
:class:`~learch_torch.core.cost_function.ScoreCache`) and gathers impulse rows; the operating system keeps what
fits in memory and reads the rest back, so a data set whose features exceed the memory trains at the cost of disk
reads.

Size on disk: ``4 d`` bytes per cell for the features (float32; 144 bytes with navigation's 36 features) plus 8
bytes per cell per example for the loss fields (float64), for the train and validation splits. The files are
written afresh at the start of every run (a resumed run rewrites them too) and are not removed afterwards.

With ``trainer.backend=ray`` every worker caches its own shard (:func:`cached_shard`) in its own folder,
``PATH/shard_S_of_N/SPLIT/`` on the machine it runs on, built one piece of about one block at a time, so the
workers together write what one local run writes.

What stays in memory: per block the cached float64 scores (8 bytes per cell), each iteration's float64 costs,
the planners and the task's own records (navigation: the images and hidden costs). A task without the
``examples_shard`` hook is built whole once (peak memory: the whole split) and then spilled. The linear learners
(``linear_mmp``, ``loglinear``, ``mmpboost``) build a float64 design of every block in memory, so they are not
out of core.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.example import ExampleSet, ExampleShard, take_shard

MANY_SHARDS = 1 << 20  # asking for shard 0 of this many gives one block and the split's block count


def _spill_shard(
    shard: ExampleShard, directory: Path, blocks: dict[int, torch.Tensor], examples: dict[int, tuple]
) -> None:
    """Write a shard's blocks and loss fields; put its blocks (by global index) and its examples on the memory
    maps (by global id, with their block and row offset) into ``blocks`` and ``examples``."""
    ex_set = shard.examples
    for b, g in enumerate(shard.blocks.tolist()):
        path = directory / f"block_{g:07d}.npy"
        np.save(path, ex_set.blocks[b].detach().cpu().contiguous().numpy())
        mapped = torch.from_numpy(np.load(path, mmap_mode="c"))  # copy-on-write: the file is never written
        blocks[g] = mapped
        mine = np.flatnonzero(ex_set.block_of == b)
        loss_path = directory / f"loss_{g:07d}.npy"
        np.save(loss_path, np.concatenate([ex_set[int(i)].loss for i in mine]) if len(mine) else np.zeros(0))
        losses = np.load(loss_path, mmap_mode="r")
        start = 0
        for i in mine.tolist():
            ex, off = ex_set[i], int(ex_set.offsets[i])
            m = ex.num_elements
            view = dataclasses.replace(ex, features=mapped[off : off + m], loss=losses[start : start + m])
            examples[int(shard.ids[i])] = (view, g, off)
            start += m


def _assemble(
    blocks: dict[int, torch.Tensor], examples: dict[int, tuple], total_examples: int, total_blocks: int
) -> ExampleShard:
    """The spilled blocks and examples (by global index) as one shard, in global order."""
    gblocks = sorted(blocks)
    local = {g: k for k, g in enumerate(gblocks)}
    ids = sorted(examples)
    ordered = [examples[i] for i in ids]
    return ExampleShard(
        ExampleSet(
            [blocks[g] for g in gblocks],
            [ex for ex, _, _ in ordered],
            [local[g] for _, g, _ in ordered],
            [off for _, _, off in ordered],
        ),
        np.asarray(ids, np.int64),
        np.asarray(gblocks, np.int64),
        int(total_examples),
        int(total_blocks),
    )


def cached_shard(
    task: Any, split: str, shard: int, num_shards: int, directory: str | os.PathLike[str]
) -> ExampleShard:
    """Shard ``shard`` of ``num_shards`` of ``split`` on memory-mapped feature blocks under ``directory`` (a Ray
    worker's own folder).

    With the task's ``examples_shard`` hook the shard is built as pieces ``shard * m + j`` (j < m) of
    ``num_shards * m`` shards, m = ceil(blocks / num_shards), so at most about one block's features are in memory
    at once. Those pieces of all workers partition the split's blocks exactly (each piece belongs to one
    worker), in contiguous runs of about equal work, as :func:`~learch_torch.core.example.assign_blocks` gives
    (in exact arithmetic the same runs as ``examples_shard(split, shard, num_shards)``). Without the hook the
    split is built whole and the shard taken from it (:func:`take_shard`).

    Args:
        task: the task.
        split: ``train``, ``val`` or ``test``.
        shard, num_shards: which shard.
        directory: where this shard's ``.npy`` files go (created; existing files are overwritten).
    """
    if not 0 <= shard < num_shards:
        raise ValueError(f"shard index must be in [0, {num_shards}), got {shard}")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    blocks: dict[int, torch.Tensor] = {}
    examples: dict[int, tuple] = {}
    if callable(getattr(task, "examples_shard", None)):
        first = task.examples_shard(split, 0, MANY_SHARDS)
        total_examples, total_blocks = first.total_examples, first.total_blocks
        del first
        m = max(-(-total_blocks // num_shards), 1)
        for j in range(m):
            _spill_shard(task.examples_shard(split, shard * m + j, num_shards * m), out, blocks, examples)
    else:
        whole = task.examples(split)
        total_examples, total_blocks = len(whole), len(whole.blocks)
        _spill_shard(take_shard(whole, shard, num_shards), out, blocks, examples)
        del whole
    return _assemble(blocks, examples, total_examples, total_blocks)


def cached_examples(task: Any, split: str, directory: str | os.PathLike[str]) -> ExampleSet:
    """The examples of ``split`` on memory-mapped feature blocks under ``directory`` (written here).

    With the task's ``examples_shard`` hook the split is built one block (shard) at a time, so at most about one
    block's features are in memory at once (block 0 is featurised twice: once to learn the block count); without
    it, ``task.examples(split)`` is built whole and spilled. The result equals ``task.examples(split)`` (same
    blocks, rows, examples and order), its features and loss fields read from the files.

    Args:
        task: the task.
        split: ``train``, ``val`` or ``test``.
        directory: where the ``.npy`` files go (created; existing files of this split are overwritten).
    """
    whole = cached_shard(task, split, 0, 1, directory)  # the one shard of one: the whole split
    if not (
        np.array_equal(whole.ids, np.arange(whole.total_examples))
        and np.array_equal(whole.blocks, np.arange(whole.total_blocks))
    ):
        raise RuntimeError(f"feature cache: the shards of split {split!r} do not cover it exactly once")
    return whole.examples


def cache_bytes(directory: str | os.PathLike[str]) -> int:
    """Bytes of the ``.npy`` files under ``directory`` (all splits)."""
    return sum(p.stat().st_size for p in Path(directory).rglob("*.npy"))
