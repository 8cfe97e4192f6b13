"""Import the compiled kernel module with an error that says how to build it."""

try:
    from learch_torch.planning import _core as core  # type: ignore[attr-defined]
except ImportError as exc:  # pragma: no cover - only without a build
    raise ImportError(
        "learch_torch's compiled planner (learch_torch.planning._core) is missing: install the package with "
        "`pip install -e .` (or `make test`), which compiles it with the system C compiler"
    ) from exc

__all__ = ["core"]
