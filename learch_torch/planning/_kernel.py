"""Import the compiled kernel modules with an error that says how to build them."""

import importlib
from types import ModuleType


def compiled(name: str, what: str) -> ModuleType:
    """The compiled module ``learch_torch.planning.<name>``.

    Args:
        name: the module's name in ``learch_torch.planning`` (``_core``, ``_soft``).
        what: what it is, for the error without a build (``compiled planner``).

    Raises:
        ImportError: the module is not built; the message says how to build it.
    """
    try:
        return importlib.import_module(f"learch_torch.planning.{name}")
    except ImportError as exc:  # pragma: no cover - only without a build
        raise ImportError(
            f"learch_torch's {what} (learch_torch.planning.{name}) is missing: install the package with "
            "`pip install -e .` (or `make test`), which compiles it with the system C compiler"
        ) from exc


core = compiled("_core", "compiled planner")

__all__ = ["compiled", "core"]
