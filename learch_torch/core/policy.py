"""Path policies: a next-move classifier on the local window of a grid, rolled out from start to goal.

Behavioural cloning (thesis 5.6) learns no cost function: it learns which of the 8 neighbouring cells the
demonstrator moves to from the r x r window of (standardised) bands around the current cell, together with the
direction and distance to the goal (the thesis' "same local state features as MMP augmented with distance and
orientation to the goal"). A :class:`PathPolicy` is such a classifier; :func:`rollout` follows its most likely
move from the start until it reaches the goal, and counts a failure where it does not:

- ``loop``: the rollout enters a cell it has visited. The move depends only on the cell (its window and the
  fixed goal), so a deterministic policy would then cycle for ever.
- ``step_cap``: more than ``step_cap * (H + W)`` moves without reaching the goal.
- ``dead_end``: with ``revisits="avoid"`` (the most likely move to a cell not yet visited, so never a loop),
  every admissible neighbour has been visited.

Moves that leave the grid (and, on 4-connected grids, diagonal moves) are never chosen: the classifier picks among
the admissible neighbours, so a dead end (no admissible move) cannot occur on a grid of two cells or more.

In a :class:`~learch_torch.core.cost_function.CostFunction` a policy is the one term whose score is 0 on every
cell: as a cost function the model is the uniform costs ``link(0) = 1`` (what A*-based baselines see), and
:func:`path_policy` tells evaluation and prediction to roll the policy out instead of planning on those costs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch
from torch import nn

from learch_torch.core.conv import _ACTIVATIONS, pad_grid
from learch_torch.planning.elements import ElementPlan, Visitation
from learch_torch.planning.grid import path_weights

__all__ = [
    "FAILURES",
    "GOAL_FEATURES",
    "MOVES",
    "MovePolicy",
    "MoveSamples",
    "PathPolicy",
    "Rollout",
    "move_logits",
    "path_policy",
    "policy_evaluation",
    "rollout",
    "rollout_examples",
    "rollout_grid",
    "stack_maps",
]

MOVES = torch.tensor([[-1, -1], [-1, 0], [-1, 1], [0, -1], [0, 1], [1, -1], [1, 0], [1, 1]])
"""(8, 2) the moves (d row, d col) a policy chooses among; the classifier's class k is ``MOVES[k]``."""
GOAL_FEATURES = 3
"""Per cell ``(d_row / d, d_col / d, 1 / d)`` with d the Euclidean distance (cells) to the goal."""
FAILURES = ("loop", "step_cap", "dead_end")
REVISITS = ("fail", "avoid")
"""How a rollout treats visited cells (module docstring)."""
"""The ways a rollout fails (module docstring)."""


@runtime_checkable
class PathPolicy(Protocol):
    """A next-move classifier on grids: (n, C, r, r) windows and (n, 3) goal features -> (n, 8) logits.

    Attributes:
        window: r, the window side (odd; cells).
        connectivity: 8 (every move of :data:`MOVES`) or 4 (no diagonal moves).
        step_cap: a rollout fails after ``step_cap * (H + W)`` moves.
        revisits: ``fail`` (entering a visited cell is a loop) or ``avoid`` (never enter one; none left: a
            dead end).
    """

    window: int
    connectivity: int
    step_cap: float
    revisits: str

    def logits(self, windows: torch.Tensor, goal: torch.Tensor) -> torch.Tensor: ...


def path_policy(model: Any) -> PathPolicy | None:
    """The policy a model holds (its last term's function, when that is a :class:`PathPolicy`), else None."""
    terms = getattr(model, "terms", None)
    if not terms:
        return None
    fn = terms[-1].fn
    return fn if isinstance(fn, PathPolicy) else None


class MovePolicy(nn.Module):
    """An MLP from the flattened r x r window of C bands and the 3 goal features to 8 move logits.

    As a cost term (``forward`` on (n, d) rows) it scores 0 everywhere: a policy defines no cost.

    Args:
        in_dim: bands C.
        window: r (odd).
        hidden: units of each hidden layer.
        layers: hidden layers (0: a linear classifier).
        activation: ``relu``, ``tanh`` or ``sigmoid``.
        connectivity: 8 or 4 (the grid planner's neighbourhood).
        step_cap: a rollout fails after ``step_cap * (H + W)`` moves.
        revisits: ``fail`` or ``avoid`` (:data:`REVISITS`).
    """

    def __init__(
        self,
        in_dim: int,
        window: int = 3,
        hidden: int = 32,
        layers: int = 1,
        activation: str = "relu",
        connectivity: int = 8,
        step_cap: float = 4.0,
        revisits: str = "fail",
    ) -> None:
        super().__init__()
        check_policy_settings(window, hidden, layers, activation, step_cap, revisits)
        if connectivity not in (4, 8):
            raise ValueError(
                f"a path policy moves on 4- or 8-connected grids, got connectivity={connectivity!r}"
            )
        self.in_dim, self.window, self.hidden, self.layers = (
            int(in_dim),
            int(window),
            int(hidden),
            int(layers),
        )
        self.activation, self.connectivity, self.step_cap = activation, int(connectivity), float(step_cap)
        self.revisits = revisits
        sizes = [self.in_dim * self.window**2 + GOAL_FEATURES] + [self.hidden] * self.layers + [len(MOVES)]
        self.linears = nn.ModuleList([nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:], strict=True)])

    def init_args(self) -> dict[str, Any]:
        return {
            "in_dim": self.in_dim,
            "window": self.window,
            "hidden": self.hidden,
            "layers": self.layers,
            "activation": self.activation,
            "connectivity": self.connectivity,
            "step_cap": self.step_cap,
            "revisits": self.revisits,
        }

    @property
    def dense(self) -> list[nn.Linear]:
        """The classifier's layers, input first."""
        return [m for m in self.linears if isinstance(m, nn.Linear)]

    def reset(self, generator: torch.Generator) -> None:
        """Weights N(0, 1 / fan_in) from ``generator``, biases 0, the output layer 0 (every move equally likely)."""
        with torch.no_grad():
            for n, lin in enumerate(self.dense):
                last = n == len(self.linears) - 1
                w = torch.randn(lin.weight.shape, generator=generator) / math.sqrt(lin.weight.shape[1])
                lin.weight.copy_(torch.zeros_like(w) if last else w)
                lin.bias.zero_()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The policy's score as a cost term: (n, d) -> (n,) zeros (a policy defines no cost)."""
        return torch.zeros(x.shape[0], dtype=torch.float64, device=x.device)

    def logits(self, windows: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """(n, C, r, r) windows and (n, 3) goal features -> (n, 8) move logits."""
        dtype = self.dense[0].weight.dtype
        h = torch.cat([windows.reshape(windows.shape[0], -1).to(dtype), goal.to(dtype)], dim=1)
        act = _ACTIVATIONS[self.activation]
        for n, lin in enumerate(self.dense):
            h = lin(h)
            if n < len(self.linears) - 1:
                h = act(h)
        return h


def check_policy_settings(
    window: Any, hidden: Any, layers: Any, activation: Any, step_cap: Any, revisits: Any = "fail"
) -> None:
    """One-line ``ValueError`` naming the ``learner.*`` key of a bad policy setting."""
    if isinstance(window, bool) or not isinstance(window, int) or window < 1 or window % 2 == 0:
        raise ValueError(f"learner.window must be an odd integer >= 1 (cells), got {window!r}")
    if isinstance(hidden, bool) or not isinstance(hidden, int) or hidden < 1:
        raise ValueError(f"learner.hidden must be a positive integer, got {hidden!r}")
    if isinstance(layers, bool) or not isinstance(layers, int) or layers < 0:
        raise ValueError(f"learner.layers must be an integer >= 0, got {layers!r}")
    if activation not in _ACTIVATIONS:
        raise ValueError(f"learner.activation must be one of {sorted(_ACTIVATIONS)}, got {activation!r}")
    if isinstance(step_cap, bool) or not isinstance(step_cap, (int, float)) or not step_cap > 0:
        raise ValueError(f"learner.step_cap must be a number > 0 (moves per cell of H + W), got {step_cap!r}")
    if revisits not in REVISITS:
        raise ValueError(f"learner.revisits must be one of {REVISITS}, got {revisits!r}")


@dataclass(frozen=True)
class Rollout(ElementPlan):
    """A policy's path (an :class:`ElementPlan` whose ``value`` is its cost under the model's costs).

    Attributes:
        reached: whether the path ends at the goal.
        failure: ``""`` when reached, else one of :data:`FAILURES`.
    """

    reached: bool = True
    failure: str = ""


@dataclass
class Maps:
    """The standardised, border-replicated maps of a set of blocks, stacked.

    Attributes:
        padded: (B, C, H_max + r - 1, W_max + r - 1) maps (block b's own (H_b, W_b) grid at the top left).
        shapes: (B, 2) int64 grid shapes.
        window: r.
    """

    padded: torch.Tensor
    shapes: torch.Tensor
    window: int

    def windows(self, block: torch.Tensor, cells: torch.Tensor) -> torch.Tensor:
        """(n, C, r, r) windows of blocks ``block`` (n,) centred at ``cells`` (n, 2)."""
        offs = torch.arange(self.window, device=cells.device)
        rr = (cells[:, 0, None] + offs)[:, :, None]  # (n, r, 1)
        cc = (cells[:, 1, None] + offs)[:, None, :]  # (n, 1, r)
        return self.padded[block[:, None, None], :, rr, cc].permute(
            0, 3, 1, 2
        )  # (n, r, r, C) -> (n, C, r, r)


def stack_maps(
    standardize: Callable[[torch.Tensor], torch.Tensor],
    blocks: Sequence[torch.Tensor],
    shapes: Sequence[tuple[int, int] | None],
    window: int,
    device: torch.device,
) -> Maps:
    """:class:`Maps` of (H*W, C) feature ``blocks`` of grid ``shapes`` (row-major cells), standardised.

    Raises:
        ValueError: a block without a grid shape (one line).
    """
    if any(s is None for s in shapes):
        raise ValueError(
            "learner=bc needs features on an image grid (examples with a grid shape, e.g. task=navigation)"
        )
    grid = [(int(s[0]), int(s[1])) for s in shapes if s is not None]
    h, w = max(s[0] for s in grid), max(s[1] for s in grid)
    p = window - 1
    padded = torch.zeros(len(blocks), blocks[0].shape[1], h + p, w + p, device=device)
    for b, (block, (hb, wb)) in enumerate(zip(blocks, grid, strict=True)):
        x = standardize(block.to(device, torch.float32)).T.reshape(-1, hb, wb)
        padded[b, :, : hb + p, : wb + p] = pad_grid(x, window)
    return Maps(padded, torch.tensor(grid, dtype=torch.int64, device=device), window)


def goal_features(cells: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
    """(n, 3) float32 ``(d_row / d, d_col / d, 1 / d)`` of ``cells`` (n, 2) towards ``goals`` (n, 2)."""
    delta = (goals - cells).to(torch.float32)
    d = delta.norm(dim=1, keepdim=True).clamp_min(1.0)
    return torch.cat([delta / d, 1.0 / d], dim=1)


def admissible(cells: torch.Tensor, shapes: torch.Tensor, connectivity: int) -> torch.Tensor:
    """(n, 8) bool: which moves from ``cells`` (n, 2) stay on grids of ``shapes`` (n, 2) (4-connected: no
    diagonals)."""
    nxt = cells[:, None, :] + MOVES.to(cells.device)[None]
    ok = (nxt >= 0).all(-1) & (nxt < shapes[:, None, :]).all(-1)
    if connectivity == 4:
        ok &= (MOVES.to(cells.device).abs().sum(1) == 1)[None]
    return ok


def move_logits(
    policy: PathPolicy, maps: Maps, block: torch.Tensor, cells: torch.Tensor, goals: torch.Tensor
) -> torch.Tensor:
    """(n, 8) logits of the moves from ``cells`` (n, 2) of blocks ``block`` (n,) towards ``goals`` (n, 2),
    inadmissible moves at -inf."""
    logits = policy.logits(maps.windows(block, cells), goal_features(cells, goals))
    ok = admissible(cells, maps.shapes[block], policy.connectivity)
    return logits.masked_fill(~ok, -math.inf)


@torch.no_grad()
def rollout(
    policy: PathPolicy,
    maps: Maps,
    block: torch.Tensor,
    starts: torch.Tensor,
    goals: torch.Tensor,
    costs: Sequence[np.ndarray] | None = None,
) -> list[Rollout]:
    """Follow the policy's most likely move from every start until its goal, a loop or the step cap.

    All N rollouts advance together: one batched classifier call per step over the rollouts still running.

    Args:
        policy: the classifier.
        maps: the stacked maps of the blocks.
        block: (N,) int64 block of each rollout.
        starts, goals: (N, 2) int64 cells.
        costs: per rollout its (H*W,) costs, for the rollouts' values (None: unit costs).

    Returns:
        N :class:`Rollout` s; ``path`` (K, 2) from the start, through the goal, the revisited cell or the cell at
        the step cap.
    """
    dev = maps.padded.device
    block, pos, goals = block.to(dev), starts.to(dev).clone(), goals.to(dev)
    n, (hmax, wmax) = len(pos), maps.padded.shape[2:]
    hmax, wmax = hmax - maps.window + 1, wmax - maps.window + 1
    caps = torch.ceil(policy.step_cap * maps.shapes[block].sum(1).double()).long()
    limit = int(caps.max()) if n else 0
    trail = torch.full((limit + 1, n, 2), -1, dtype=torch.int64, device=dev)
    trail[0] = pos
    visited = torch.zeros(n, hmax * wmax, dtype=torch.bool, device=dev)
    rows = torch.arange(n, device=dev)
    visited[rows, pos[:, 0] * wmax + pos[:, 1]] = True
    steps = torch.zeros(n, dtype=torch.int64, device=dev)
    failure = torch.zeros(n, dtype=torch.int64, device=dev)  # 0 running or reached, else 1 + FAILURES index
    active = ~(pos == goals).all(1)
    for t in range(limit):
        idx = active.nonzero().squeeze(1)
        if not len(idx):
            break
        logits = move_logits(policy, maps, block[idx], pos[idx], goals[idx])
        if policy.revisits == "avoid":  # no move onto a visited cell; none left: a dead end
            nxt = pos[idx, None, :] + MOVES.to(dev)[None]
            near = nxt[..., 0].clamp(0, hmax - 1) * wmax + nxt[..., 1].clamp(0, wmax - 1)
            logits = logits.masked_fill(visited[idx[:, None], near], -math.inf)
            dead = torch.isinf(logits).all(1)
            failure[idx[dead]], active[idx[dead]] = 3, False
            idx, logits = idx[~dead], logits[~dead]
        new = pos[idx] + MOVES.to(dev)[logits.argmax(1)]
        pos[idx], steps[idx], trail[t + 1, idx] = new, steps[idx] + 1, new
        flat = new[:, 0] * wmax + new[:, 1]
        revisit = visited[idx, flat]
        visited[idx, flat] = True
        done = (new == goals[idx]).all(1)
        loop = revisit & ~done
        capped = (steps[idx] >= caps[idx]) & ~done & ~loop
        failure[idx[loop]], failure[idx[capped]] = 1, 2
        active[idx[done | loop | capped]] = False
    return [
        _rollout(
            trail[: int(steps[i]) + 1, i].cpu().numpy(),
            int(failure[i]),
            int(maps.shapes[block[i], 1]),
            None if costs is None else costs[i],
        )
        for i in range(n)
    ]


def _rollout(path: np.ndarray, failure: int, width: int, costs: np.ndarray | None) -> Rollout:
    """The :class:`Rollout` of a (K, 2) path on a grid of ``width`` columns (``failure``: 0, 1 loop, 2 cap)."""
    w = path_weights(path)
    flat = path[:, 0] * width + path[:, 1]
    uniq, inv = np.unique(flat, return_inverse=True)
    vis = Visitation(uniq, np.bincount(inv, weights=w, minlength=len(uniq)))
    value = vis.total if costs is None else vis.dot(costs)
    return Rollout(vis, float(value), path, failure == 0, "" if failure == 0 else FAILURES[failure - 1])


def demo_path(example: Any) -> np.ndarray:
    """The ordered (K, 2) cells of an example's demonstration (``example.info["path"]``, as grid tasks keep it).

    Raises:
        ValueError: the example keeps no ordered path, it jumps more than one cell, or it steps diagonally where
            its planner is 4-connected (one line).
    """
    path = example.info.get("path") if isinstance(getattr(example, "info", None), dict) else None
    if path is None:
        raise ValueError(
            f"learner=bc learns next moves from ordered demonstrations: example {example.name!r} keeps no "
            "info['path'] of (K, 2) grid cells; use a task of grid paths (task=navigation)"
        )
    path = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    if len(path) > 1 and np.abs(np.diff(path, axis=0)).max() > 1:
        raise ValueError(
            f"learner=bc: the demonstration of example {example.name!r} jumps more than one cell between "
            "consecutive cells; give 8-connected paths"
        )
    if int(getattr(getattr(example, "planner", None), "connectivity", 8)) == 4 and len(path) > 1:
        if (np.abs(np.diff(path, axis=0)).sum(axis=1) > 1).any():  # its NLL would be infinite
            raise ValueError(
                f"learner=bc: the demonstration of example {example.name!r} steps diagonally on a 4-connected "
                "grid; give 4-connected paths or plan 8-connected (task.connectivity=8)"
            )
    return path


@dataclass
class MoveSamples:
    """Every demonstrated move of a set of examples: the classifier's training (or validation) data.

    Attributes:
        block: (n,) int64 feature block of each move's example.
        cells: (n, 2) int64 the cell moved from.
        goals: (n, 2) int64 its demonstration's goal (last cell).
        labels: (n,) int64 the move's index in :data:`MOVES`.
    """

    block: torch.Tensor
    cells: torch.Tensor
    goals: torch.Tensor
    labels: torch.Tensor

    @classmethod
    def of(cls, examples: Any) -> MoveSamples:
        """The moves of every example's :func:`demo_path` (steps that stay in a cell are dropped)."""
        parts: list[tuple[np.ndarray, ...]] = []
        for b, ex in zip(examples.block_of, examples, strict=True):
            path = demo_path(ex)
            step = np.diff(path, axis=0)
            keep = np.abs(step).sum(1) > 0
            code = (step[keep, 0] + 1) * 3 + (step[keep, 1] + 1)  # 0..8 without 4 (no move)
            cells = path[:-1][keep]
            parts.append(
                (np.full(len(cells), int(b)), cells, np.tile(path[-1], (len(cells), 1)), code - (code > 4))
            )
        cat = [np.concatenate([p[k] for p in parts]) if parts else np.zeros((0,)) for k in range(4)]
        return cls(*(torch.from_numpy(np.asarray(c, dtype=np.int64)) for c in cat))

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    def take(self, idx: torch.Tensor) -> MoveSamples:
        """The moves ``idx`` (m,)."""
        return MoveSamples(self.block[idx], self.cells[idx], self.goals[idx], self.labels[idx])

    def logits(self, policy: PathPolicy, maps: Maps) -> torch.Tensor:
        """(n, 8) masked logits of these moves' cells (:func:`move_logits`)."""
        dev = maps.padded.device
        return move_logits(policy, maps, self.block.to(dev), self.cells.to(dev), self.goals.to(dev))


@torch.no_grad()
def move_scores(
    policy: PathPolicy, maps: Maps, samples: MoveSamples, chunk: int = 4096
) -> tuple[float, float]:
    """The classifier's mean negative log-likelihood of the demonstrated moves, ``-mean_j log p(a_j | x_j)``,
    and its accuracy (the fraction of moves whose most likely class is the demonstrated one); in chunks."""
    nll, hits = 0.0, 0
    for i in range(0, len(samples), chunk):
        part = samples.take(torch.arange(i, min(i + chunk, len(samples))))
        logits = part.logits(policy, maps)
        labels = part.labels.to(logits.device)
        nll += float(torch.nn.functional.cross_entropy(logits, labels, reduction="sum"))
        hits += int((logits.argmax(1) == labels).sum())
    n = max(len(samples), 1)
    return nll / n, hits / n


def rollout_examples(
    model: Any, examples: Any, costs: Sequence[np.ndarray] | None = None, maps: Maps | None = None
) -> list[Rollout]:
    """The rollouts of ``model``'s policy from every example's start to its goal (its grid planner's ``start``
    and ``goal``), valued under ``costs`` (``maps``: the examples' :func:`stack_maps`, when already built)."""
    policy = path_policy(model)
    if policy is None:
        raise ValueError("the model holds no path policy")
    planners = [ex.planner for ex in examples]
    if not all(hasattr(p, "start") and hasattr(p, "goal") for p in planners):
        raise ValueError(
            "learner=bc rolls out grid paths: the examples need grid path planners (task=navigation)"
        )
    if maps is None:
        maps = stack_maps(model.standardizer, examples.blocks, examples.shapes, policy.window, model.device)
    starts = torch.tensor([p.start for p in planners], dtype=torch.int64).reshape(-1, 2)
    goals = torch.tensor([p.goal for p in planners], dtype=torch.int64).reshape(-1, 2)
    block = torch.as_tensor(np.asarray(examples.block_of), dtype=torch.int64)
    return rollout(policy, maps, block, starts, goals, costs)


def rollout_grid(
    model: Any,
    features: torch.Tensor,
    shape: Sequence[int],
    start: Sequence[int],
    goal: Sequence[int],
    costs: np.ndarray | None = None,
) -> Rollout:
    """The rollout of ``model``'s policy on one (H*W, d) feature block of grid ``shape`` from ``start`` to
    ``goal`` (valued under (H*W,) ``costs``; None: unit costs)."""
    policy = path_policy(model)
    if policy is None:
        raise ValueError("the model holds no path policy")
    grid = (int(shape[0]), int(shape[1]))
    maps = stack_maps(model.standardizer, [features], [grid], policy.window, model.device)
    cells = torch.tensor([list(start), list(goal)], dtype=torch.int64)
    (out,) = rollout(
        policy,
        maps,
        torch.zeros(1, dtype=torch.int64),
        cells[:1],
        cells[1:],
        None if costs is None else [costs],
    )
    return out


def policy_evaluation(
    model: Any, examples: Any, costs: Sequence[np.ndarray], hooks: Any = None, prefix: str = ""
) -> tuple[dict[str, float], list[Rollout]]:
    """A policy's metrics on examples and its rollouts.

    ``objective`` is the mean negative log-likelihood of the demonstrated moves (what behavioural cloning
    descends; the MMP objective of Eq. 6.1 does not apply to a policy), ``move_accuracy`` the classifier's
    accuracy on them, ``rollout_failures`` the fraction of rollouts that do not reach the goal and
    ``rollout_FAILURE`` the fraction of each kind; the task's metrics (``hooks``) are of the rollouts.
    """
    policy = path_policy(model)
    assert policy is not None
    maps = stack_maps(model.standardizer, examples.blocks, examples.shapes, policy.window, model.device)
    nll, accuracy = move_scores(policy, maps, MoveSamples.of(examples))
    rollouts = rollout_examples(model, examples, costs, maps)
    out = {f"{prefix}objective": nll, f"{prefix}move_accuracy": accuracy}
    out[f"{prefix}rollout_failures"] = float(np.mean([not r.reached for r in rollouts])) if rollouts else 0.0
    for kind in FAILURES:
        out[f"{prefix}rollout_{kind}"] = (
            float(np.mean([r.failure == kind for r in rollouts])) if rollouts else 0.0
        )
    if hooks is not None:
        out.update({f"{prefix}{k}": v for k, v in hooks.metrics(examples, costs, rollouts).items()})
    return out, rollouts
