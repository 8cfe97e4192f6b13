"""What a plain ``pip install learch-torch`` brings is enough: nothing under learch_torch/ imports a package
outside pyproject's base dependencies (the full fresh-venv check is scripts/check_plain_install.py)."""

import ast
import re
import sys
from importlib.metadata import PackageNotFoundError, packages_distributions, requires
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib") if sys.version_info >= (3, 11) else pytest.importorskip("tomli")

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "learch_torch"


def normalise(name: str) -> str:
    """PEP 503 name: lower case, runs of -_. as one dash."""
    return re.sub(r"[-_.]+", "-", name).lower()


def base_dependencies() -> set[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return {normalise(re.split(r"[\s<>=!~;\[]", d, maxsplit=1)[0]) for d in project["dependencies"]}


def installed_closure(names: set[str]) -> set[str]:
    """``names`` and everything they require (unconditional requirements only, not extras), as installed here:
    what a plain install of them brings."""
    seen, todo = set(), list(names)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        try:
            reqs = requires(name) or []
        except PackageNotFoundError:
            continue
        todo += [normalise(re.split(r"[\s<>=!~;\[(]", r, maxsplit=1)[0]) for r in reqs if "extra ==" not in r]
    return seen


def guarded(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    """Whether an import sits in a ``try`` that catches ImportError (an optional dependency with a fallback)."""
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.Try):
            for h in node.handlers:
                names = [h.type] if not isinstance(h.type, ast.Tuple) else list(h.type.elts)
                if any(
                    isinstance(n, ast.Name) and n.id in ("ImportError", "ModuleNotFoundError") for n in names
                ):
                    return True
    return False


def imported_modules(path: Path) -> set[str]:
    """Top-level names of the absolute imports in a source file, optional (ImportError-guarded) ones left out."""
    tree = ast.parse(path.read_text(), str(path))
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and not guarded(node, parents):
            out |= {a.name.split(".")[0] for a in node.names}
        elif (
            isinstance(node, ast.ImportFrom)
            and node.level == 0
            and node.module
            and not guarded(node, parents)
        ):
            out.add(node.module.split(".")[0])
    return out


def test_the_import_scanner_sees_lazy_imports_and_skips_guarded_ones(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "import os, numpy.linalg\nfrom . import sibling\n"
        "def f():\n    from sklearn.tree import DecisionTreeRegressor\n"
        "try:\n    import threadpoolctl\nexcept ImportError:\n    threadpoolctl = None\n"
    )
    assert imported_modules(src) == {"os", "numpy", "sklearn"}


def imports_outside(deps: set[str]) -> dict[str, list[str]]:
    """Third-party imports under learch_torch/ that no distribution in ``deps`` provides: module -> files."""
    dists = {mod: {normalise(d) for d in ds} for mod, ds in packages_distributions().items()}
    missing: dict[str, list[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for mod in imported_modules(path):
            if mod in sys.stdlib_module_names or mod == "learch_torch":
                continue
            owners = dists.get(mod)
            if owners is None:
                missing.setdefault(f"{mod} (not installed here)", []).append(str(path.relative_to(ROOT)))
            elif not owners & deps:
                missing.setdefault(f"{mod} (from {sorted(owners)})", []).append(str(path.relative_to(ROOT)))
    return missing


def test_every_import_in_the_package_is_a_base_dependency_or_the_standard_library():
    """Imports may come from a base dependency or from what one of them requires (omegaconf from hydra-core,
    yaml from omegaconf): both arrive with a plain install. An extra (test, bench, repro) does not count."""
    direct = base_dependencies()
    assert {"torch", "scikit-learn", "hydra-core"} <= direct
    missing = imports_outside(installed_closure(direct))
    assert not missing, f"imports outside pyproject's base dependencies {sorted(direct)}: {missing}"


def test_the_check_catches_the_tree_regressor_without_scikit_learn():
    """The bug this guards against: regressor=tree imports scikit-learn, once only in an extra."""
    missing = imports_outside(installed_closure(base_dependencies() - {"scikit-learn"}))
    assert any(k.startswith("sklearn") for k in missing)
    assert "learch_torch/core/regressors.py" in next(v for k, v in missing.items() if k.startswith("sklearn"))
