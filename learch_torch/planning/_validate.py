"""Input checks shared by the grid and graph planners: every user error becomes a ValueError or TypeError
with a message that says what is wrong, before the compiled kernels (which trust their inputs) run."""

from __future__ import annotations

import numbers
import os
from collections.abc import Sequence

import numpy as np

_MAX_CELLS = 2**31 - 2  # the kernels store parents as int32


def as_cost_grid(costs: object, name: str = "costs") -> np.ndarray:
    """Return ``costs`` as a C-contiguous float32/float64 (H, W) array with entries > 0 or +inf.

    float32 and float64 arrays are used as they are (no copy when already contiguous); other real dtypes
    are converted to float64.
    """
    arr = np.asarray(costs)
    if arr.dtype == np.bool_ or arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be a real-valued array, got dtype {arr.dtype}")
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (rows, cols), got {arr.ndim}-D with shape {arr.shape}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if arr.size > _MAX_CELLS:
        raise ValueError(f"{name} has {arr.size} cells; at most {_MAX_CELLS} are supported")
    bad = ~(arr > 0)  # catches NaN, zero, negatives and -inf in one pass
    if bad.any():
        idx = np.unravel_index(int(np.argmax(bad)), arr.shape)
        value = float(arr[idx])
        what = "NaN" if np.isnan(value) else f"{value!r} (costs must be > 0; use inf to block a cell)"
        raise ValueError(f"{name}[{idx[0]}, {idx[1]}] is {what}")
    return np.ascontiguousarray(arr)


def as_cell(point: object, shape: tuple[int, int], name: str) -> tuple[int, int]:
    """Check that ``point`` is an integer (row, col) inside a grid of ``shape``."""
    if isinstance(point, np.ndarray):
        point = point.tolist()
    if not isinstance(point, Sequence) or len(point) != 2:
        raise ValueError(f"{name} must be a (row, col) pair, got {point!r}")
    if not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in point):
        raise TypeError(f"{name} must hold two integers, got {point!r}")
    r, c = int(point[0]), int(point[1])
    if not (0 <= r < shape[0] and 0 <= c < shape[1]):
        raise ValueError(f"{name} {(r, c)} lies outside the map of shape {shape}")
    return r, c


def as_node(node: object, n: int, name: str) -> int:
    """Check that ``node`` is an integer index in [0, n)."""
    if not isinstance(node, numbers.Integral) or isinstance(node, bool):
        raise TypeError(f"{name} must be an integer node index, got {node!r}")
    if not 0 <= int(node) < n:
        raise ValueError(f"{name} {int(node)} is outside the graph's nodes [0, {n})")
    return int(node)


def as_real_array(x: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Return ``x`` as a C-contiguous float64 array of ``shape``; a TypeError unless it is real-valued (not
    bool), a ValueError for another shape."""
    arr = np.asarray(x)
    if arr.dtype == np.bool_ or arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be a real-valued array, got dtype {arr.dtype}")
    if arr.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def as_heuristic(heuristic: object, shape: tuple[int, ...], name: str = "heuristic") -> np.ndarray:
    """Return a per-element heuristic as C-contiguous float64 of ``shape``, finite and >= 0."""
    arr = as_real_array(heuristic, shape, name)
    bad = ~np.isfinite(arr) | (arr < 0)
    if bad.any():
        idx = np.unravel_index(int(np.argmax(bad)), arr.shape)
        raise ValueError(
            f"{name}{list(idx)} is {float(arr[idx])!r}; heuristic values must be finite and >= 0"
        )
    return arr


def as_weight(weight: object) -> float:
    """Check the heuristic inflation factor."""
    if not isinstance(weight, numbers.Real) or isinstance(weight, bool):
        raise TypeError(f"weight must be a real number, got {weight!r}")
    w = float(weight)
    if not (np.isfinite(w) and w >= 0):
        raise ValueError(f"weight must be finite and >= 0, got {w!r}")
    return w


def as_connectivity(connectivity: object) -> int:
    """Check the grid neighbourhood: 4 (axial) or 8 (axial and diagonal)."""
    if connectivity not in (4, 8) or isinstance(connectivity, bool):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")
    return int(connectivity)  # type: ignore[arg-type]


def default_threads() -> int:
    """The CPUs this process may use: the batch planners' default number of threads."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS/Windows
        return os.cpu_count() or 1


def as_threads(threads: object) -> int:
    """Return a batch planner's ``threads`` (None: :func:`default_threads`) as a positive integer."""
    if threads is None:
        return default_threads()
    if not isinstance(threads, int) or isinstance(threads, bool) or threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    return threads
